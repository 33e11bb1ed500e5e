//! Images/s of nanou-train's training steps on the CPU (burn flex backend), the Rust half of
//! `bench/train_throughput.sh`. Same cases, batch sizes, warm-up and median-of-windows protocol
//! as `bench/keras_twin.py`; prints one JSON line per case.
//!
//! `nanou-rust-throughput [--width 1.0] [--student-batch 16] [--teacher-batch 8] [--windows 5]
//! [--steps 3] [--warmup 2] [--cases student_float,teacher_train]` (`--cases`: a comma-separated
//! subset, e.g. to profile one case; default all)
//!
//! Inputs are random tensors made once before timing: no data loading is measured.

use std::time::Instant;

use anyhow::{Context, bail};
use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use nanou_train::run::loss::{DistillLoss, bce_with_logits};
use nanou_train::{BuNet, BuNetConfig, NanoUConfig, QuantMode};

/// Command-line options, named as keras_twin.py's.
struct Opts {
    width: f64,
    student_batch: usize,
    teacher_batch: usize,
    windows: usize,
    steps: usize,
    warmup: usize,
    /// Cases to run; empty = all.
    cases: Vec<String>,
}

impl Opts {
    fn runs(&self, case: &str) -> bool {
        self.cases.is_empty() || self.cases.iter().any(|c| c == case)
    }
}

const CASES: [&str; 5] =
    ["student_qad_kd_teacher_fwd", "student_qad_kd_precomputed", "student_float", "teacher_train", "teacher_forward"];

fn parse_opts() -> anyhow::Result<Opts> {
    let mut o = Opts { width: 1.0, student_batch: 16, teacher_batch: 8, windows: 5, steps: 3, warmup: 2, cases: Vec::new() };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().with_context(|| format!("{flag} needs a value"))?;
        let bad = |e: &dyn std::fmt::Display| anyhow::anyhow!("{flag} {value}: {e}");
        match flag.as_str() {
            "--width" => o.width = value.parse().map_err(|e| bad(&e))?,
            "--student-batch" => o.student_batch = value.parse().map_err(|e| bad(&e))?,
            "--teacher-batch" => o.teacher_batch = value.parse().map_err(|e| bad(&e))?,
            "--windows" => o.windows = value.parse().map_err(|e| bad(&e))?,
            "--steps" => o.steps = value.parse().map_err(|e| bad(&e))?,
            "--warmup" => o.warmup = value.parse().map_err(|e| bad(&e))?,
            "--cases" => o.cases = value.split(',').map(str::to_owned).collect(),
            _ => bail!("unknown option {flag}"),
        }
    }
    if o.windows == 0 || o.steps == 0 || o.student_batch == 0 || o.teacher_batch == 0 {
        bail!("--windows, --steps and the batch sizes must be at least 1");
    }
    if let Some(c) = o.cases.iter().find(|c| !CASES.contains(&c.as_str())) {
        bail!("--cases: unknown case {c} (cases: {})", CASES.join(", "));
    }
    Ok(o)
}

/// Runs `step` `warmup` times untimed, then `windows` windows of `steps` steps; returns the
/// images/s of every window.
fn measure(o: &Opts, batch: usize, mut step: impl FnMut() -> anyhow::Result<f32>) -> anyhow::Result<Vec<f64>> {
    for _ in 0..o.warmup {
        step()?;
    }
    let mut rates = Vec::with_capacity(o.windows);
    for _ in 0..o.windows {
        let t0 = Instant::now();
        for _ in 0..o.steps {
            step()?;
        }
        rates.push((o.steps * batch) as f64 / t0.elapsed().as_secs_f64());
    }
    Ok(rates)
}

fn median(rates: &[f64]) -> f64 {
    let mut v = rates.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 { v[m] } else { (v[m - 1] + v[m]) / 2.0 }
}

fn report(case: &str, batch: usize, o: &Opts, rates: &[f64]) {
    let round = |r: f64| (r * 100.0).round() / 100.0;
    let line = serde_json::json!({
        "stack": "rust",
        "case": case,
        "batch": batch,
        "images_per_s": round(median(rates)),
        "windows": rates.iter().map(|&r| round(r)).collect::<Vec<_>>(),
        "teacher_width": o.width,
        "backend": "burn 0.22.1 flex",
    });
    println!("{line}");
}

/// Random inputs in [−1, 1] and Bernoulli labels, NCHW.
struct Batch {
    x: Tensor<4>,
    y: Tensor<4>,
    valid: Tensor<4>,
}

fn batch(n: usize, device: &Device) -> Batch {
    Batch {
        x: Tensor::random([n, 3, 60, 80], Distribution::Uniform(-1.0, 1.0), device),
        y: Tensor::random([n, 1, 60, 80], Distribution::Bernoulli(0.5), device),
        valid: Tensor::ones([n, 1, 60, 80], device),
    }
}

/// Student QAD steps (fake quantization with observers, KD loss); the frozen teacher's forward
/// is in the step unless `precomputed` is set.
fn student_qad(o: &Opts, teacher: &BuNet, plain: &Device, device: &Device, precomputed: bool) -> anyhow::Result<Vec<f64>> {
    let n = o.student_batch;
    let mut model = NanoUConfig::new().init(device);
    let mut qs = model.new_quant_state(0.01);
    let mut optim = AdamWConfig::new().with_weight_decay(1e-4).init();
    let loss_fn = DistillLoss { temperature: 4.0, alpha: 0.5 };
    let b = batch(n, device);
    let fixed = teacher.forward(b.x.clone().without_autodiff().to_device(plain)).to_device(device);
    measure(o, n, || {
        let z_t = if precomputed {
            fixed.clone()
        } else {
            teacher.forward(b.x.clone().without_autodiff()).to_device(device)
        };
        qs.begin(QuantMode::Observe);
        let z_s = model.forward(b.x.clone(), &mut qs)?;
        let loss = loss_fn.forward(z_s, z_t, b.y.clone(), b.valid.clone());
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-3, model.clone(), grads);
        Ok(value)
    })
}

/// Student steps without fake quantization, BCE only.
fn student_float(o: &Opts, device: &Device) -> anyhow::Result<Vec<f64>> {
    let n = o.student_batch;
    let mut model = NanoUConfig::new().init(device);
    let mut qs = model.new_quant_state(0.01);
    let mut optim = AdamWConfig::new().with_weight_decay(1e-4).init();
    let b = batch(n, device);
    measure(o, n, || {
        qs.begin(QuantMode::Float);
        let loss = bce_with_logits(model.forward(b.x.clone(), &mut qs)?, b.y.clone(), b.valid.clone());
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-3, model.clone(), grads);
        Ok(value)
    })
}

/// Teacher training steps on hard labels.
fn teacher_train(o: &Opts, device: &Device) -> anyhow::Result<Vec<f64>> {
    let n = o.teacher_batch;
    let mut model = BuNetConfig::new().with_width_multiplier(o.width).init(device)?;
    let mut optim = AdamWConfig::new().with_weight_decay(1e-3).init();
    let b = batch(n, device);
    measure(o, n, || {
        let loss = bce_with_logits(model.forward(b.x.clone()), b.y.clone(), b.valid.clone());
        let value = loss.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-3, model.clone(), grads);
        Ok(value)
    })
}

/// Teacher inference (no autodiff), reading the logits back so the work is done.
fn teacher_forward(o: &Opts, teacher: &BuNet, plain: &Device) -> anyhow::Result<Vec<f64>> {
    let n = o.teacher_batch;
    let b = batch(n, plain);
    measure(o, n, || Ok(teacher.forward(b.x.clone()).sum().into_scalar::<f32>()))
}

fn main() -> anyhow::Result<()> {
    let o = parse_opts()?;
    // As `nanou` does: reuse freed tensor memory (see nanou_flex_ops::allocator).
    nanou_flex_ops::allocator::keep_freed_memory();
    let plain = Device::flex();
    let device = plain.clone().autodiff();
    device.seed(1);
    // The frozen teacher lives on the plain device: no autodiff graph is recorded for it.
    let teacher = BuNetConfig::new().with_width_multiplier(o.width).init(&plain)?.valid();
    let (sb, tb) = (o.student_batch, o.teacher_batch);
    if o.runs(CASES[0]) {
        report(CASES[0], sb, &o, &student_qad(&o, &teacher, &plain, &device, false)?);
    }
    if o.runs(CASES[1]) {
        report(CASES[1], sb, &o, &student_qad(&o, &teacher, &plain, &device, true)?);
    }
    if o.runs(CASES[2]) {
        report(CASES[2], sb, &o, &student_float(&o, &device)?);
    }
    if o.runs(CASES[3]) {
        report(CASES[3], tb, &o, &teacher_train(&o, &device)?);
    }
    if o.runs(CASES[4]) {
        report(CASES[4], tb, &o, &teacher_forward(&o, &teacher, &plain)?);
    }
    Ok(())
}
