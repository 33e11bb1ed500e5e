//! `nanou pipeline [--preset default|smoke|paper] [--data DIR] [--out DIR] [--seed N]`: synth (if no data) →
//! teacher → student QAD → INT8 export → evaluation (teacher FP32, student QAT-float, student
//! INT8 host engine vs LiteRT) → report → a ready-to-flash model copy.
//!
//! Resumable: a stage whose output exists and is complete is skipped (training checkpoints
//! say `finished`; every file and the data folder are written beside their target and renamed
//! into place, `nanou_io`), and unfinished training resumes from `last.ckpt`. OUT and the two
//! training folders are locked while the pipeline runs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use burn::prelude::Device;
use clap::ValueEnum;
use nanou_data::synth::{SynthConfig, generate};
use nanou_data::{Dataset, INPUT_H, INPUT_W, Split};
use nanou_eval::plot::{ModelSweep, QualitativeSample};
use nanou_eval::report::{AgreementEntry, CurvesSource, ModelRow, row_labels};
use nanou_eval::{Agreement, ReportInput, write_report};
use nanou_export::{ExportRequest, export_checkpoint, write_model};
use nanou_io::{Role, RunLock, refuse_overlap, write_atomic};
use nanou_train::store::run_record::dataset_hash;
use nanou_train::{Checkpoint, Event, RunSpec, TrainConfig, train_student, train_teacher};

use nanou_score::{EngineRun, Outcome, compiled_agreement, evaluate, evaluate_host_engine, load_split};

use crate::stop::{self, unfinished};

/// What the pipeline runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// The default recipe (`presets/default.toml`) on 4,000 built-in synthetic frames in 400
    /// sequences: a model worth deploying, in about a quarter of an hour on 2 cores.
    Default,
    /// The default recipe for one epoch per phase on 56 frames: seconds, to check a set-up.
    Smoke,
    /// `presets/tinyagri.toml`: the SPEC §4 schedule (hours to days on a CPU).
    Paper,
}

impl Preset {
    /// Built-in synthetic set size (sequences, frames per sequence) when no --data is given.
    /// Many short sequences: frames of one sequence are near-duplicates, so diversity comes from
    /// sequences. With 20 of 100 frames, validation held 4 sequences and swung by 0.15 mIoU
    /// between epochs; on 300 unseen scenes, teachers trained on 200 of 10 beat those on 100 of
    /// 20 by 1.3 and 1.4 points on two data seeds, and 400 of 5 fell between. Twice as many of
    /// 10, in the same number of steps (the recipe's sample budget), gave students 1.5 to 2.3
    /// points more on those scenes for every seed tried (bench/README.md).
    fn synthetic_size(self) -> (usize, usize) {
        match self {
            Preset::Smoke => (7, 8),
            Preset::Default | Preset::Paper => (400, 10),
        }
    }
}

/// Arguments of `nanou pipeline`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to run.
    #[arg(long, value_enum, default_value = "default")]
    pub preset: Preset,
    /// Dataset root; without it a synthetic set is generated into OUT/data.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Output folder (resumable: rerun with the same folder to continue).
    #[arg(long, default_value = "runs/pipeline")]
    pub out: PathBuf,
    /// Seed of both trainings (initialisation, data order, augmentation); the built-in data
    /// stays the same, so runs with different seeds show the spread on the same frames.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override both training phases' epoch counts.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Synthetic set size when no --data: sequences (default: 400; smoke: 7).
    #[arg(long)]
    pub sequences: Option<usize>,
    /// Frames per synthetic sequence (default: 10; smoke: 8).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Skip the LiteRT comparison.
    #[arg(long)]
    pub no_oracle: bool,
    /// Skip the compile-time engine check (it builds `nanou-compiled` with `cargo` in the
    /// source checkout this binary was built from).
    #[arg(long)]
    pub no_compiled: bool,
}

const DEFAULT: &str = include_str!("../../../../presets/default.toml");
const PAPER: &str = include_str!("../../../../presets/tinyagri.toml");

fn preset_config(args: &Args) -> anyhow::Result<TrainConfig> {
    let text = match args.preset {
        Preset::Default | Preset::Smoke => DEFAULT,
        Preset::Paper => PAPER,
    };
    let mut c = TrainConfig::from_toml_str(text).map_err(anyhow::Error::msg).context("parsing the built-in preset")?;
    if args.preset == Preset::Smoke {
        c.name = "smoke".into();
        c.teacher.set_epochs(1);
        c.student.set_epochs(1);
    }
    if let Some(e) = args.epochs {
        c.teacher.set_epochs(e);
        c.student.set_epochs(e);
    }
    if let Some(seed) = args.seed {
        c.seed = seed;
    }
    c.validate()?;
    Ok(c)
}

/// The settings a run was started with, in `OUT/pipeline.json`: its outputs are only valid for
/// them, so a rerun with others is refused instead of reporting the old run as done.
const RECORD_FILE: &str = "pipeline.json";

#[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    preset: String,
    /// `--data`, resolved; `None`: the built-in synthetic set of `synthetic` (sequences, frames).
    data: Option<String>,
    synthetic: Option<(usize, usize)>,
    seed: u64,
    /// Teacher and student epoch limits as configured (a larger `--data` set runs fewer: the
    /// sample budget; each phase's checkpoint records what it ran).
    epochs: (usize, usize),
}

impl RunRecord {
    fn of(args: &Args, config: &TrainConfig) -> anyhow::Result<Self> {
        let data = match &args.data {
            Some(d) => Some(std::fs::canonicalize(d).with_context(|| format!("reading --data {}", d.display()))?.display().to_string()),
            None => None,
        };
        let (sequences, frames) = args.preset.synthetic_size();
        Ok(Self {
            preset: format!("{:?}", args.preset).to_lowercase(),
            synthetic: data.is_none().then(|| (args.sequences.unwrap_or(sequences), args.frames.unwrap_or(frames))),
            data,
            seed: config.seed,
            epochs: (config.teacher.epochs, config.student.epochs),
        })
    }

    /// Whether `out` already records this run; an error if it records another that made outputs
    /// (a start that made none, say one refused at `--sequences 0`, is simply recorded anew).
    fn check(&self, out: &Path) -> anyhow::Result<bool> {
        let path = out.join(RECORD_FILE);
        if !path.is_file() {
            return Ok(false);
        }
        let before: Self = serde_json::from_slice(&std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?)
            .with_context(|| format!("reading {}", path.display()))?;
        if before != *self && crate::run_dir::first_entry_besides(out, &[RECORD_FILE])?.is_none() {
            return Ok(false);
        }
        if before != *self {
            bail!(
                "{} holds a pipeline run with other settings (recorded {}; now {}): rerun with its settings to resume it, or use a new --out",
                out.display(),
                serde_json::to_string(&before)?,
                serde_json::to_string(self)?
            );
        }
        Ok(true)
    }
}

fn stage(i: usize, name: &str, what: &str) -> anyhow::Result<()> {
    errln!("[{i}/6] {name}: {what}")
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let started = Instant::now();
    let config = preset_config(&args)?;
    if let Some(data) = &args.data {
        refuse_overlap(Role::new("--out", &args.out), &[Role::new("--data", data)])?;
    }
    crate::run_dir::refuse_foreign(&args.out, RECORD_FILE, &[], "pipeline")?;
    let _lock = RunLock::acquire(&args.out)?;
    let record = RunRecord::of(&args, &config)?;
    if !record.check(&args.out)? {
        // Before any output, so that every folder with outputs says what made them.
        write_atomic(&args.out.join(RECORD_FILE), &serde_json::to_vec_pretty(&record)?)?;
    }
    let data_root = prepare_data(&args)?;
    let train = load_split(&data_root, Split::Train)?;
    let val = load_split(&data_root, Split::Val)?;
    let test = load_split(&data_root, Split::Test)?;

    let teacher = train_phase(2, "teacher", &config, &train, &val, &args.out.join("teacher"), &data_root, None)?;
    let student = train_phase(3, "student", &config, &train, &val, &args.out.join("student"), &data_root, Some(&teacher))?;

    // Exported on every start (seconds): a resumed run ships the export of its own student,
    // never a model.tflite that something else left in the folder.
    let model = args.out.join("model.tflite");
    let root = data_root.display().to_string();
    let req = ExportRequest { checkpoint: &student, calibration: Some((val.samples(), &root)), recalibrate: false, sigmoid: false };
    let exported = export_checkpoint(&req)?;
    match std::fs::read(&model) {
        Ok(old) if old == exported.bytes => stage(4, "export", &format!("{} exists, the student's export byte for byte, skipped", model.display()))?,
        Ok(_) => {
            stage(4, "export", &format!("{} is not the export of {}: replaced by it", model.display(), student.display()))?;
            write_model(&model, &exported.bytes)?;
        }
        Err(_) => {
            stage(4, "export", "INT8 TFLite from the QAT observers")?;
            write_model(&model, &exported.bytes)?;
        }
    }

    stage(5, "eval", &format!("{} test images: teacher FP32, student QAT-float, student INT8 host and compiled engines", test.len()))?;
    let oracle = !args.no_oracle;
    let mut rows = vec![
        (row_labels::TEACHER_FP32, evaluate(&teacher, test.samples(), 0.5, false)?),
        (row_labels::STUDENT_QAT_FLOAT, evaluate(&student, test.samples(), 0.5, false)?),
    ];
    let (host, host_run) = evaluate_host_engine(&model, test.samples(), 0.5, oracle)?;
    rows.push((row_labels::STUDENT_INT8_HOST, host));
    let compiled = if args.no_compiled { Err("--no-compiled".to_string()) } else { compiled_row(&model, &test, &host_run)? };
    if let Ok((outcome, _)) = &compiled {
        rows.push((row_labels::STUDENT_INT8_COMPILED, outcome.clone()));
    }
    for (label, o) in &rows {
        errln!("  {}", o.one_line("test").replacen(&o.kind, label, 1))?;
    }
    let eval_json = args.out.join("eval.json");
    let json: serde_json::Value = rows.iter().map(|(l, o)| (l.to_string(), serde_json::to_value(o).unwrap_or_default())).collect();
    write_atomic(&eval_json, &serde_json::to_vec_pretty(&json)?)?;

    stage(6, "report", "report.md + report.html, deploy copy")?;
    let report_dir = args.out.join("report");
    let input = report_input(&args, &config, &data_root, &test, &rows, &compiled, &model)?;
    let files = write_report(&input, &report_dir)?;
    let deploy = args.out.join("deploy");
    std::fs::create_dir_all(&deploy).with_context(|| format!("creating {}", deploy.display()))?;
    let flash = deploy.join("nano_u_int8.tflite");
    write_atomic(&flash, &std::fs::read(&model).with_context(|| format!("reading {}", model.display()))?)?;

    let qat = rows[1].1.summary.metrics.miou;
    let int8 = &rows[2].1;
    let gap = (int8.summary.metrics.miou - qat).abs() * 100.0;
    let compiled_note = match &compiled {
        Ok((_, a)) if a.equal == a.total => "byte-identical to the host engine".to_string(),
        Ok((_, a)) => format!("{} of {} bytes differ from the host engine", a.total - a.equal, a.total),
        Err(note) => format!("not run: {note}"),
    };
    outln!(
        "pipeline done in {:.0} s: INT8 mIoU {:.4} vs QAT-float {:.4} ({gap:.2} points, {}), LiteRT: {}; compiled engine: {compiled_note}; \
         report {}; flash {} (firmware: scripts/mcu-measure.sh {} --target cortex-m)",
        started.elapsed().as_secs_f64(),
        int8.summary.metrics.miou,
        qat,
        if gap <= 0.5 { "within 0.5" } else { "OUTSIDE 0.5" },
        match &int8.litert {
            Some(a) if a.equal == a.total => "byte-identical on the whole test split".to_string(),
            Some(a) => format!("{} of {} bytes differ", a.total - a.equal, a.total),
            None => int8.litert_note.clone().unwrap_or_default(),
        },
        files.html.display(),
        flash.display(),
        flash.display(),
    )
}

/// The compiled-engine row and its agreement with the host engine, or why it did not run.
fn compiled_row(model: &Path, test: &Dataset, host: &EngineRun) -> anyhow::Result<Result<(Outcome, Agreement), String>> {
    errln!("  compiling {} into the compile-time engine (nanou-compiled, first build takes a minute)", model.display())?;
    compiled_agreement(row_labels::STUDENT_INT8_COMPILED, model, test.samples(), host, 0.5)
}

/// The dataset root: `--data`, or a synthetic set in OUT/data (generated once).
fn prepare_data(args: &Args) -> anyhow::Result<PathBuf> {
    if let Some(d) = &args.data {
        stage(1, "data", &format!("using {}", d.display()))?;
        return Ok(d.clone());
    }
    let root = args.out.join("data");
    if root.join("split.json").is_file() {
        stage(1, "data", &format!("{} exists, skipped", root.display()))?;
        return Ok(root);
    }
    let (sequences, frames) = args.preset.synthetic_size();
    let cfg = SynthConfig { sequences: args.sequences.unwrap_or(sequences), frames: args.frames.unwrap_or(frames), ..SynthConfig::default() };
    stage(1, "data", &format!("synthesising {} frames into {}", cfg.sequences * cfg.frames, root.display()))?;
    // `generate` builds the set beside `root` and renames it: a half-written set is never taken as done.
    let s = generate(&root, &cfg, &|| {})?;
    errln!("  frames train/val/test = {:?}, path fraction {:.2}", s.frames, s.path_fraction)?;
    Ok(root)
}

/// A finished phase is reused only on the data it was trained on: training's own `--resume`
/// check never runs for it, and `--data` may have been refilled since (`prepare --force`).
fn refuse_other_data(record: &nanou_train::RunRecord, train: &Dataset, val: &Dataset, out: &Path, data_root: &Path) -> anyhow::Result<()> {
    let now = dataset_hash([train.samples(), val.samples()]);
    record
        .check_data(&now, &data_root.display().to_string())
        .map_err(|e| anyhow::anyhow!("{}: {e}: rerun on that data, or use a new --out", out.display()))
}

/// Trains one phase unless its checkpoint says finished; returns the best checkpoint.
#[allow(clippy::too_many_arguments)]
fn train_phase(
    i: usize,
    name: &str,
    config: &TrainConfig,
    train: &Dataset,
    val: &Dataset,
    out: &Path,
    data_root: &Path,
    teacher: Option<&Path>,
) -> anyhow::Result<PathBuf> {
    let _lock = RunLock::acquire(out)?;
    let (last, best) = (out.join("last.ckpt"), out.join("best.ckpt"));
    if last.is_file() && best.is_file() {
        let state = Checkpoint::load(&last)?.state;
        if state.finished {
            refuse_other_data(&state.manifest, train, val, out, data_root)?;
            stage(i, name, &format!("{} finished, skipped", last.display()))?;
            return Ok(best);
        }
    }
    let resume = last.is_file();
    let config = &config.fitted_to(train.samples().len());
    let phase = if teacher.is_some() { &config.student } else { &config.teacher };
    stage(i, name, &format!("{}{} epochs", if resume { "resuming, " } else { "" }, phase.epochs))?;
    let stop = stop::flag()?;
    let spec = RunSpec {
        config,
        train: train.samples(),
        val: val.samples(),
        out_dir: out,
        device: Device::flex(),
        resume,
        stop: stop.clone(),
        data_root: data_root.display().to_string(),
    };
    let mut on_event = |e: &Event| match e {
        Event::Epoch(r) => stop::progress(
            &stop,
            format_args!(
                "  {name} epoch {}: train loss {:.4}, val loss {:.4}, val mIoU {:.4} ({:.0} s)",
                r.epoch + 1,
                r.train_loss,
                r.val_loss,
                r.val_miou,
                r.seconds
            ),
        ),
        Event::Candidate { seed, index, count, epochs } => {
            stop::progress(&stop, format_args!("  {name} restart candidate {}/{count}: seed {seed}, {epochs} epochs", index + 1))
        }
        Event::Chosen { seed, metric, .. } => {
            stop::progress(&stop, format_args!("  {name}: chose seed {seed} (best validation metric {metric:.4})"))
        }
        Event::Batch { .. } => {}
    };
    let summary = stop::while_training(|| match teacher {
        None => train_teacher(&spec, &mut on_event),
        Some(t) => train_student(&spec, t, &mut on_event),
    })?;
    if let Some(err) = unfinished(&summary, "rerun the pipeline to resume") {
        return Err(err.context(format!("{name} training")));
    }
    Ok(summary.best_checkpoint)
}

fn report_input(
    args: &Args,
    config: &TrainConfig,
    data_root: &Path,
    test: &Dataset,
    rows: &[(&str, Outcome)],
    compiled: &Result<(Outcome, Agreement), String>,
    model: &Path,
) -> anyhow::Result<ReportInput> {
    let mut input = ReportInput::new(&format!("Nano-U pipeline ({})", config.name), &data_root.display().to_string());
    for (label, o) in rows {
        input.rows.push(ModelRow::from_summary(label, &o.summary));
        input.sweeps.push(ModelSweep { label: label.to_string(), rows: o.summary.sweep.clone() });
    }
    for phase in ["teacher", "student"] {
        let csv = args.out.join(phase).join("metrics.csv");
        if csv.is_file() {
            input.curves.push(CurvesSource::Csv { title: phase.to_string(), path: csv });
        }
    }
    if let Some(a) = rows[2].1.litert {
        input.agreement.push(AgreementEntry { engine: "nanou host engine".into(), reference: "LiteRT BUILTIN_REF".into(), agreement: a });
    }
    match compiled {
        Ok((_, a)) => input.agreement.push(AgreementEntry {
            engine: "nanou compiled engine (nanou_macros::model!)".into(),
            reference: "nanou host engine".into(),
            agreement: *a,
        }),
        Err(note) => input.notes.push(format!("{}: not run ({note}).", row_labels::STUDENT_INT8_COMPILED)),
    }
    input.notes.push(format!(
        "The same compiled engine runs on the MCU: scripts/mcu-measure.sh {} --target cortex-m.",
        args.out.join("deploy/nano_u_int8.tflite").display()
    ));
    if let Some(note) = &rows[2].1.litert_note {
        input.notes.push(format!("LiteRT comparison not run: {note}"));
    }
    let graph = nanou_tflite::read_file(model)?;
    input.manifest = nanou_tflite::contract::ModelMetadata::read(&graph).and_then(|m| serde_json::to_value(m).ok());
    let (teacher, int8) = (&rows[0].1, &rows[2].1);
    for (k, s) in test.samples().iter().enumerate().take(teacher.first_preds.len().min(int8.first_preds.len())) {
        input.qualitative.push(QualitativeSample {
            name: s.name.clone(),
            width: INPUT_W as u32,
            height: INPUT_H as u32,
            image_rgb: s.image.iter().map(|&v| nanou_data::preprocess::denormalize_value(v)).collect(),
            ground_truth: s.mask.clone(),
            teacher: teacher.first_preds[k].clone(),
            student_int8: int8.first_preds[k].clone(),
        });
    }
    Ok(input)
}
