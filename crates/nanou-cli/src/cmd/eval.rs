//! `nanou eval --model (model.tflite | CKPT) --data DIR --split test [--json]`: pooled metrics,
//! image-wise mIoU, per-sequence breakdown, threshold sweep; for `.tflite` also the share of
//! INT8 pixels identical to LiteRT BUILTIN_REF.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail};
use burn::prelude::*;
use nanou_data::{Dataset, INPUT_H, INPUT_W, LoadOptions, Sample, Split};
use nanou_engine::Model;
use nanou_engine::npy::NpyArray;
use nanou_eval::threshold::logit_of;
use nanou_eval::{Agreement, EvalSummary, Evaluator, Int8Threshold, OutputDomain};
use nanou_export::load_student_checkpoint;
use nanou_kernels::quant::{QuantParams, quantize_f32};
use nanou_train::batch::make_batch;
use nanou_train::{Checkpoint, ModelKind, QuantMode, load_teacher};

/// Arguments of `nanou eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// An INT8 `.tflite` (run by the host engine) or a training checkpoint (float / QAT twin).
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset root.
    #[arg(long)]
    pub data: PathBuf,
    /// Split to score.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Probability threshold.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
    /// Skip the LiteRT comparison even when the oracle venv is present.
    #[arg(long)]
    pub no_oracle: bool,
    /// Print the full result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The result of scoring one model on one split.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    /// What was scored ("INT8 host engine", "student QAT-float", "teacher FP32", ...).
    pub kind: String,
    /// Images scored.
    pub images: usize,
    /// Metrics.
    pub summary: EvalSummary,
    /// INT8 outputs against LiteRT BUILTIN_REF (`.tflite` only, when the oracle ran).
    pub litert: Option<Agreement>,
    /// Why the LiteRT comparison did not run.
    pub litert_note: Option<String>,
    /// Thresholded predictions of the first [`KEEP_PREDICTIONS`] images (for report pictures).
    #[serde(skip)]
    pub first_preds: Vec<Vec<bool>>,
}

/// How many images' predictions an [`Outcome`] keeps.
pub const KEEP_PREDICTIONS: usize = 6;

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let split = parse_split(&args.split)?;
    let data = load_split(&args.data, split)?;
    let outcome = evaluate(&args.model, data.samples(), args.threshold, !args.no_oracle)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&outcome)?)
    } else {
        outln!("{}", one_line(&args.split, &outcome))
    }
}

/// `train`/`val`/`test`.
pub fn parse_split(s: &str) -> anyhow::Result<Split> {
    Split::ALL.into_iter().find(|sp| sp.dir_name() == s).with_context(|| format!("unknown split `{s}` (train, val or test)"))
}

/// Loads a split; an empty one is an error.
pub fn load_split(root: &Path, split: Split) -> anyhow::Result<Dataset> {
    let data = Dataset::open(root, split, &LoadOptions::default())
        .with_context(|| format!("loading the {} split of {}", split.dir_name(), root.display()))?;
    if data.is_empty() {
        bail!("the {} split of {} is empty", split.dir_name(), root.display());
    }
    Ok(data)
}

/// The one-line summary.
pub fn one_line(split: &str, o: &Outcome) -> String {
    let m = &o.summary.metrics;
    let mut s = format!(
        "{} on {split} ({} images): mIoU {:.4} F1 {:.4} P {:.4} R {:.4} F0.5 {:.4} | image-wise mIoU {}",
        o.kind,
        o.images,
        m.miou,
        m.f1,
        m.precision,
        m.recall,
        m.f05,
        o.summary.image_wise.miou.map_or("n/a".to_string(), |v| format!("{v:.4}"))
    );
    match (&o.litert, &o.litert_note) {
        (Some(a), _) => s += &format!(" | {:.4}% of INT8 pixels identical to LiteRT BUILTIN_REF (max {} LSB)", 100.0 * a.share(), a.max_abs_diff),
        (None, Some(note)) => s += &format!(" | LiteRT comparison not run: {note}"),
        _ => {}
    }
    s
}

/// Scores `model` (`.tflite` or checkpoint) on `samples`.
pub fn evaluate(model: &Path, samples: &[Sample], threshold: f32, oracle: bool) -> anyhow::Result<Outcome> {
    if samples.is_empty() {
        bail!("no samples to evaluate");
    }
    if model.extension().is_some_and(|e| e == "tflite") {
        evaluate_tflite(model, samples, threshold, oracle)
    } else {
        evaluate_checkpoint(model, samples, threshold)
    }
}

/// INT8 input of a sample: the preprocessing path's floats, quantized with the model's input.
pub fn int8_input(s: &Sample, q: QuantParams) -> Vec<i8> {
    s.image.iter().map(|&v| quantize_f32(v, q)).collect()
}

fn params_of(info: &nanou_engine::TensorInfo) -> anyhow::Result<QuantParams> {
    info.quant.with_context(|| format!("tensor `{}` is not quantized", info.name))
}

/// Output domain of `model` (the model contract's rule: its manifest, else its LOGISTIC signature).
fn output_domain(model: &Path, out_q: QuantParams) -> anyhow::Result<OutputDomain> {
    let graph = nanou_tflite::read_file(model).with_context(|| format!("reading {}", model.display()))?;
    Ok(OutputDomain::of(&graph, out_q))
}

/// What the host engine computed over a set of samples.
pub struct EngineRun {
    /// Stacked int8 inputs (the one preprocessing path, quantized with the model's input).
    pub inputs: Vec<i8>,
    /// Stacked int8 outputs, one 60×80 mask per sample.
    pub outputs: Vec<i8>,
    /// Quantization of the outputs.
    pub output_q: QuantParams,
}

/// Runs the host engine over all samples.
pub fn run_engine(model: &Path, samples: &[Sample]) -> anyhow::Result<EngineRun> {
    let mut engine = Model::load(model).with_context(|| format!("loading {}", model.display()))?;
    let (input, output) = (engine.input().clone(), engine.output().clone());
    let want_in = [1, INPUT_H, INPUT_W, 3];
    let want_out = [1, INPUT_H, INPUT_W, 1];
    if input.shape != want_in {
        bail!("{}: input shape {:?} does not match the data ({want_in:?}, NHWC)", model.display(), input.shape);
    }
    if output.shape != want_out {
        bail!("{}: output shape {:?} is not a 60×80 one-channel mask ({want_out:?}): wrong model type for this data", model.display(), output.shape);
    }
    let (in_q, output_q) = (params_of(&input)?, params_of(&output)?);
    let mut xs = Vec::with_capacity(samples.len() * INPUT_H * INPUT_W * 3);
    let mut ys = vec![0i8; samples.len() * INPUT_H * INPUT_W];
    for (s, y) in samples.iter().zip(ys.chunks_mut(INPUT_H * INPUT_W)) {
        let x = int8_input(s, in_q);
        engine.run(&x, y).with_context(|| format!("engine on `{}`", s.name))?;
        xs.extend(x);
    }
    Ok(EngineRun { inputs: xs, outputs: ys, output_q })
}

fn evaluate_tflite(model: &Path, samples: &[Sample], threshold: f32, oracle: bool) -> anyhow::Result<Outcome> {
    Ok(evaluate_host_engine(model, samples, threshold, oracle)?.0)
}

/// Scores a `.tflite` run by the host engine (with the LiteRT comparison when `oracle`), and
/// returns what the engine computed, for callers that compare other engines with it.
pub fn evaluate_host_engine(model: &Path, samples: &[Sample], threshold: f32, oracle: bool) -> anyhow::Result<(Outcome, EngineRun)> {
    let run = run_engine(model, samples)?;
    let mut outcome = score_int8("INT8 host engine", model, samples, &run.outputs, run.output_q, threshold)?;
    if oracle {
        match litert_agreement(model, &run.inputs, &run.outputs, samples.len())? {
            Ok(a) => outcome.litert = Some(a),
            Err(note) => outcome.litert_note = Some(note),
        }
    } else {
        outcome.litert_note = Some("--no-oracle".into());
    }
    Ok((outcome, run))
}

/// Scores the int8 outputs `ys` of `model` (one 60×80 mask per sample, in order).
pub fn score_int8(kind: &str, model: &Path, samples: &[Sample], ys: &[i8], out_q: QuantParams, threshold: f32) -> anyhow::Result<Outcome> {
    let domain = output_domain(model, out_q)?;
    let mut ev = Evaluator::new(threshold)?;
    let cut = Int8Threshold::new(threshold, out_q, domain)?;
    let mut first_preds = Vec::new();
    for (s, y) in samples.iter().zip(ys.chunks(INPUT_H * INPUT_W)) {
        ev.add_int8(&s.sequence, y, &s.mask, out_q, domain)?;
        if first_preds.len() < KEEP_PREDICTIONS {
            first_preds.push(y.iter().map(|&q| cut.is_positive(q)).collect());
        }
    }
    Ok(Outcome { kind: kind.into(), images: samples.len(), summary: ev.summary(), litert: None, litert_note: None, first_preds })
}

fn evaluate_checkpoint(path: &Path, samples: &[Sample], threshold: f32) -> anyhow::Result<Outcome> {
    let device = Device::flex();
    let ckpt = Checkpoint::load(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
    let mut ev = Evaluator::new(threshold)?;
    let kind;
    let mut forward: Box<dyn FnMut(Tensor<4>) -> anyhow::Result<Tensor<4>>> = match ckpt.state.kind {
        ModelKind::Teacher => {
            let teacher = load_teacher(path, &device)?;
            kind = "teacher FP32".to_string();
            Box::new(move |x| Ok(teacher.forward(x)))
        }
        ModelKind::Student => {
            let loaded = load_student_checkpoint(path, &device)?;
            let (mut quant, mode) = match loaded.observers {
                Some(q) => (q, QuantMode::Frozen),
                None => (loaded.model.new_quant_state(0.01), QuantMode::Float),
            };
            kind = if mode == QuantMode::Frozen { "student QAT-float" } else { "student FP32" }.to_string();
            let model = loaded.model;
            Box::new(move |x| {
                quant.begin(mode);
                Ok(model.forward(x, &mut quant)?)
            })
        }
    };
    let cut = logit_of(threshold);
    let mut first_preds = Vec::new();
    for chunk in samples.chunks(32) {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let batch = make_batch(&refs, None, &device)?;
        let logits = forward(batch.images)?.into_data().try_to_vec::<f32>().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        for (s, z) in chunk.iter().zip(logits.chunks(INPUT_H * INPUT_W)) {
            ev.add_logits(&s.sequence, z, &s.mask)?;
            if first_preds.len() < KEEP_PREDICTIONS {
                first_preds.push(z.iter().map(|&v| f64::from(v) > cut).collect());
            }
        }
    }
    Ok(Outcome { kind, images: samples.len(), summary: ev.summary(), litert: None, litert_note: None, first_preds })
}

/// The LiteRT oracle: an interpreter and the checkout's `tests/oracle/oracle.py`.
pub struct Oracle {
    /// Python with the pinned oracle packages.
    pub python: PathBuf,
    /// The oracle script.
    pub script: PathBuf,
}

/// Finds the oracle, or says every place it looked: the interpreter is `NANOU_ORACLE_PYTHON` if
/// set, else the `.venv` that `scripts/oracle-venv.sh` makes at the root of a checkout; the
/// checkouts tried are the one this binary was built in, then the one above the binary's
/// `target/` folder (a checkout moved or copied after its build).
pub fn find_oracle() -> Result<Oracle, String> {
    let mut roots = vec![workspace_root()];
    // target/<profile>/nanou → the checkout holding target/.
    if let Some(root) = std::env::current_exe().ok().and_then(|exe| exe.ancestors().nth(3).map(Path::to_path_buf)) {
        roots.push(root);
    }
    let env = std::env::var_os("NANOU_ORACLE_PYTHON").map(PathBuf::from);
    let mut looked = Vec::new();
    for root in &roots {
        let python = env.clone().unwrap_or_else(|| root.join(".venv/bin/python"));
        let script = root.join("tests/oracle/oracle.py");
        if python.exists() && script.is_file() {
            return Ok(Oracle { python, script });
        }
        looked.push(format!("{} with {}", python.display(), script.display()));
    }
    Err(format!("oracle venv absent (looked for {}; run scripts/oracle-venv.sh or set NANOU_ORACLE_PYTHON)", looked.join(", then ")))
}

/// The source checkout this binary was built from (holds `tests/oracle/oracle.py`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs LiteRT BUILTIN_REF on the same int8 inputs. `Ok(Err(note))` when the oracle is absent.
pub fn litert_agreement(model: &Path, xs: &[i8], ys: &[i8], n: usize) -> anyhow::Result<Result<Agreement, String>> {
    let Oracle { python: py, script } = match find_oracle() {
        Ok(oracle) => oracle,
        Err(note) => return Ok(Err(note)),
    };
    let dir = std::env::temp_dir().join(format!("nanou-eval-oracle-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let input = dir.join("x.npy");
    NpyArray::from_i8(vec![n, INPUT_H, INPUT_W, 3], xs).write(&input)?;
    let out = dir.join("y.litert.npy");
    let model = model.canonicalize().with_context(|| format!("resolving {}", model.display()))?;
    let jobs = dir.join("jobs.json");
    std::fs::write(&jobs, serde_json::to_vec(&serde_json::json!({"jobs": [{"model": model, "input": input, "litert": out}]}))?)?;
    let status = Command::new(&py).arg(&script).arg(&jobs).status().with_context(|| format!("starting {}", py.display()))?;
    if !status.success() {
        bail!("oracle {} failed ({status})", script.display());
    }
    let results: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("jobs.json.results.json"))?)?;
    let verdict = results["results"][0]["litert"].as_str().unwrap_or("missing result").to_string();
    if verdict != "ok" {
        bail!("LiteRT BUILTIN_REF could not run {}: {verdict}", model.display());
    }
    let reference = NpyArray::read(&out)?.as_i8().context("LiteRT output is not int8")?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Ok(Agreement::compare(ys, &reference)?))
}
