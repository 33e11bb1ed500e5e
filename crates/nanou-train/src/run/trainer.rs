//! The training loops: BU-Net on hard labels, Nano-U by quantization-aware distillation.
//!
//! One loop serves both ([`Task`] supplies the loss and the validation pass). After every epoch
//! the whole training state is checkpointed atomically to `OUT/last.ckpt`, and the best epoch
//! (by the configured metric) to `OUT/best.ckpt`; every shuffle and augmentation draw is a pure
//! function of (seed, epoch, batch), so `--resume` continues bit-exactly, also after a Ctrl-C
//! in the middle of an epoch.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::Bytes;
use nanou_data::Sample;
use nanou_eval::{Confusion, Metrics};

use crate::config::PhaseConfig;
use crate::error::{Result, TrainError};
use crate::models::bunet::BuNet;
use crate::models::init::seeded_init;
use crate::models::nano_u::NanoU;
use crate::quant::observer::{QuantMode, QuantState};
use crate::run::batch::{Batch, batch_rng, epoch_order, make_batch};
use crate::run::early_stop::{EarlyStopping, Verdict};
use crate::run::freeze::{StudentInit, forward_frozen_prefix, load_init};
use crate::run::loss::{DistillLoss, bce_with_logits};
use crate::run::plateau::ReduceLrOnPlateau;
use crate::run::schedule::Step;
use crate::run::spec::{Event, RunSpec, TrainSummary};
use crate::store::atomic_write::write_atomic;
use crate::store::checkpoint::{Checkpoint, CheckpointState, EpochRecord, EpochSums, ModelKind, Position};
use crate::store::run_record::{RunRecord, dataset_hash};
use crate::store::metrics_csv::write_metrics_csv;
use crate::store::model_record::{load_model, load_teacher, model_bytes};

/// Validation batch size (no gradients, so larger than training batches).
const VAL_BATCH: usize = 32;

/// What differs between teacher and student training.
trait Task {
    type Model: Module + Clone;
    /// Loss of one training batch on the autodiff device.
    fn train_loss(&mut self, model: &Self::Model, batch: &Batch) -> Result<Tensor<1>>;
    /// Validation logits `[n, 1, h, w]` of a batch on the inference model.
    fn val_logits(&mut self, model: &Self::Model, images: Tensor<4>) -> Result<Tensor<4>>;
    /// Observers to store in checkpoints.
    fn observers(&self) -> Option<QuantState>;
    /// Restores observers from a checkpoint.
    fn restore_observers(&mut self, _quant: QuantState) {}
}

struct TeacherTask;

impl Task for TeacherTask {
    type Model = BuNet;
    fn train_loss(&mut self, model: &BuNet, batch: &Batch) -> Result<Tensor<1>> {
        let logits = model.forward(batch.images.clone());
        Ok(bce_with_logits(logits, batch.labels.clone(), batch.valid.clone()))
    }
    fn val_logits(&mut self, model: &BuNet, images: Tensor<4>) -> Result<Tensor<4>> {
        Ok(model.forward(images))
    }
    fn observers(&self) -> Option<QuantState> {
        None
    }
}

struct StudentTask {
    /// Frozen teacher in inference mode, on the non-autodiff device.
    teacher: BuNet,
    loss: DistillLoss,
    quant: QuantState,
    /// Leading stages kept fixed (decoder-only transfer, [`crate::run::freeze`]); 0 = none.
    frozen_stages: usize,
}

impl Task for StudentTask {
    type Model = NanoU;
    fn train_loss(&mut self, model: &NanoU, batch: &Batch) -> Result<Tensor<1>> {
        // The teacher sees exactly the augmented batch the student sees, without autodiff.
        let plain = batch.images.clone().detach().without_autodiff();
        let teacher_logits = self.teacher.forward(plain).to_device(&batch.images.device());
        self.quant.begin(QuantMode::Observe);
        let student_logits = match self.frozen_stages {
            0 => model.forward(batch.images.clone(), &mut self.quant)?,
            n => forward_frozen_prefix(model, batch.images.clone(), &mut self.quant, n)?,
        };
        Ok(self.loss.forward(student_logits, teacher_logits.detach(), batch.labels.clone(), batch.valid.clone()))
    }
    fn val_logits(&mut self, model: &NanoU, images: Tensor<4>) -> Result<Tensor<4>> {
        // Validate the fake-quantized twin: what the INT8 export computes.
        self.quant.begin(QuantMode::Frozen);
        model.forward(images, &mut self.quant)
    }
    fn observers(&self) -> Option<QuantState> {
        Some(self.quant.clone())
    }
    fn restore_observers(&mut self, quant: QuantState) {
        self.quant = quant;
    }
}

/// Trains the BU-Net teacher on hard labels; `events` receives progress.
pub fn train_teacher(spec: &RunSpec<'_>, events: &mut dyn FnMut(&Event)) -> Result<TrainSummary> {
    spec.config.validate()?;
    let config = spec.config.fitted_to(spec.train.len());
    let spec = &spec.with(&config, spec.out_dir, spec.resume);
    let device = spec.device.clone().autodiff();
    let model = seeded_init(&device, spec.config.seed, || spec.config.teacher_architecture().init(&device))?;
    run(spec, ModelKind::Teacher, &spec.config.teacher, model, &mut TeacherTask, events)
}

/// One student run with `spec.config.seed` (no restarts).
pub(crate) fn train_one_student(
    spec: &RunSpec<'_>,
    teacher_ckpt: &Path,
    init: Option<&StudentInit<'_>>,
    events: &mut dyn FnMut(&Event),
) -> Result<TrainSummary> {
    let device = spec.device.clone().autodiff();
    let teacher = load_teacher(teacher_ckpt, &spec.device)?;
    let (model, quant, frozen_stages) = match init {
        None => {
            let model = seeded_init(&device, spec.config.seed, || Ok::<_, TrainError>(spec.config.student_architecture().init(&device)))?;
            let quant = model.new_quant_state(spec.config.observer_momentum);
            (model, quant, 0)
        }
        Some(i) => {
            let (model, quant) = load_init(i.checkpoint, &device, spec.config)?;
            (model, quant, i.freeze.frozen_stages())
        }
    };
    let mut task = StudentTask { teacher, loss: spec.config.distill, quant, frozen_stages };
    run(spec, ModelKind::Student, &spec.config.student, model, &mut task, events)
}

fn optimizer_for(phase: &PhaseConfig) -> ModuleOptimizer {
    AdamWConfig::new().with_weight_decay(phase.weight_decay as f32).with_epsilon(1e-7).init()
}

/// Fresh state of a new run.
fn fresh_state(spec: &RunSpec<'_>, kind: ModelKind, phase: &PhaseConfig, observers: Option<QuantState>) -> Result<CheckpointState> {
    let config = spec.config;
    let goal = config.select_by.goal();
    let config_json = serde_json::to_value(config).map_err(|e| TrainError::Config { field: "config", reason: e.to_string() })?;
    Ok(CheckpointState {
        kind,
        position: Position { epoch: 0, batch: 0 },
        sums: EpochSums::default(),
        seed: config.seed,
        scheduler: ReduceLrOnPlateau::new(phase.lr, config.plateau.factor, config.plateau.patience, config.plateau.min_lr),
        early_stopping: EarlyStopping::new(phase.early_stop_patience, goal),
        observers,
        history: Vec::new(),
        finished: false,
        manifest: RunRecord::new(config_json, config.seed, dataset_hash([spec.train, spec.val]), spec.data_root.clone()),
    })
}

/// A resumed run that ended at its epoch limit goes on when resumed with a larger one; an
/// early-stopped run stays stopped (its patience ran out, a larger limit does not change that).
/// Under the cosine schedule the longer limit also stretches the decay, unless
/// `[schedule] horizon_epochs` pinned it: only then is the result the longer run's.
fn extended(mut state: CheckpointState, phase: &PhaseConfig) -> CheckpointState {
    if state.finished && !state.early_stopping.exhausted() && state.position.epoch < phase.epochs {
        state.finished = false;
    }
    state
}

/// The loop shared by both phases.
fn run<T: Task>(
    spec: &RunSpec<'_>,
    kind: ModelKind,
    phase: &PhaseConfig,
    mut model: T::Model,
    task: &mut T,
    events: &mut dyn FnMut(&Event),
) -> Result<TrainSummary> {
    std::fs::create_dir_all(spec.out_dir)
        .map_err(|source| TrainError::Io { op: "create output directory", path: spec.out_dir.into(), source })?;
    let last_path = spec.out_dir.join("last.ckpt");
    let best_path = spec.out_dir.join("best.ckpt");
    if spec.train.is_empty() || spec.val.is_empty() {
        return Err(TrainError::Config { field: "data", reason: "training and validation splits must be non-empty".into() });
    }
    let train: Vec<&Sample> = match spec.config.max_train_samples {
        0 => spec.train.iter().collect(),
        n => spec.train.iter().take(n).collect(),
    };
    let mut optim = optimizer_for(phase);
    // The last checkpoint of this run on disk (saved or resumed from) and its finished epochs:
    // what a diverging run names as the one to fall back to.
    let mut last_good: Option<(PathBuf, usize)> = None;
    let mut state = if spec.resume {
        let ckpt = Checkpoint::load(&last_path)?;
        if ckpt.state.kind != kind {
            return Err(TrainError::Corrupt { what: "checkpoint", path: last_path, reason: format!("holds a {:?}, not a {kind:?}", ckpt.state.kind) });
        }
        ckpt.state
            .manifest
            .check_resume(spec.config, &dataset_hash([spec.train, spec.val]), &spec.data_root)
            .map_err(|reason| TrainError::ResumeMismatch { path: last_path.clone(), reason })?;
        last_good = Some((last_path.clone(), ckpt.state.history.len()));
        model = load_model(model, ckpt.model, &last_path)?;
        optim = optim.from_bytes(Bytes::from_bytes_vec(ckpt.optimizer)).map_err(|e| TrainError::Corrupt {
            what: "optimizer record",
            path: last_path.clone(),
            reason: e.to_string(),
        })?;
        if let Some(q) = ckpt.state.observers.clone() {
            task.restore_observers(q);
        }
        extended(ckpt.state, phase)
    } else {
        fresh_state(spec, kind, phase, task.observers())?
    };
    let augment = spec.config.augment;
    let batches = train.len().div_ceil(phase.batch_size);
    let device = model.devices().first().cloned().unwrap_or_else(|| spec.device.clone().autodiff());
    let mut interrupted = false;
    let mut early_stopped = state.finished && state.early_stopping.exhausted();
    while !state.finished && state.position.epoch < phase.epochs {
        let epoch = state.position.epoch;
        let started = Instant::now();
        let plateau_lr = state.scheduler.lr;
        let mut lr = plateau_lr;
        let order = epoch_order(state.seed, epoch, train.len());
        for b in state.position.batch..batches {
            let picked: Vec<&Sample> = order[b * phase.batch_size..((b + 1) * phase.batch_size).min(train.len())]
                .iter()
                .map(|&i| train[i])
                .collect();
            let step = Step { epoch, batch: b, batches, epochs: spec.config.schedule.horizon(phase.epochs) };
            lr = spec.config.schedule.cosine_lr(phase.lr, step).unwrap_or(plateau_lr);
            let mut rng = batch_rng(state.seed, epoch, b);
            let batch = make_batch(&picked, Some((&augment, &mut rng)), &device)?;
            let loss = task.train_loss(&model, &batch)?;
            let value = loss.clone().into_scalar::<f32>();
            if !value.is_finite() {
                // The checkpoints on disk stay as they are: all finite.
                return Err(TrainError::Diverged { epoch, what: format!("the training loss of batch {b}"), value: value.into(), last_good });
            }
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(lr, model, grads);
            state.sums.loss_sum += f64::from(value) * picked.len() as f64;
            state.sums.samples += picked.len();
            state.position.batch = b + 1;
            events(&Event::Batch { epoch, batch: b, batches, loss: value });
            if spec.stop.load(Ordering::SeqCst) && b + 1 < batches {
                state.observers = task.observers();
                save(&last_path, &state, &model, Some(&optim))?;
                interrupted = true;
                break;
            }
        }
        if interrupted {
            break;
        }
        let (val_loss, val_miou) = validate(task, &model, spec.val)?;
        let train_loss = state.sums.loss_sum / state.sums.samples.max(1) as f64;
        // A non-finite epoch is never saved: neither as best.ckpt nor as last.ckpt, so that
        // every checkpoint loads and `--resume` never continues from diverged weights.
        for (what, value) in [("the mean training loss", train_loss), ("the validation loss", val_loss), ("the validation mIoU", val_miou)] {
            if !value.is_finite() {
                return Err(TrainError::Diverged { epoch, what: what.into(), value, last_good });
            }
        }
        let record = EpochRecord {
            epoch,
            train_loss,
            val_loss,
            val_miou,
            lr,
            seconds: started.elapsed().as_secs_f64(),
        };
        state.history.push(record);
        state.scheduler.step(spec.config.plateau.monitor.to_minimize(val_loss, val_miou));
        let metric = spec.config.select_by.pick(val_loss, val_miou);
        let verdict = state.early_stopping.step(epoch, metric);
        state.position = Position { epoch: epoch + 1, batch: 0 };
        state.sums = EpochSums::default();
        state.observers = task.observers();
        if verdict == Verdict::Stop {
            state.finished = true;
            early_stopped = true;
        }
        if state.position.epoch >= phase.epochs {
            state.finished = true;
        }
        if verdict == Verdict::Improved {
            save(&best_path, &state, &model, None)?;
        }
        save(&last_path, &state, &model, Some(&optim))?;
        last_good = Some((last_path.clone(), state.history.len()));
        write_metrics_csv(&spec.out_dir.join("metrics.csv"), &state.history)?;
        events(&Event::Epoch(record));
        if spec.stop.load(Ordering::SeqCst) && !state.finished {
            interrupted = true;
            break;
        }
    }
    write_manifest(spec.out_dir, &state.manifest)?;
    let best_epoch = state.early_stopping.best_epoch;
    Ok(TrainSummary {
        epochs_done: state.history.len(),
        best_epoch,
        best_metric: state.early_stopping.best,
        best_val_miou: best_epoch.and_then(|e| state.history.iter().find(|r| r.epoch == e)).map(|r| r.val_miou),
        early_stopped,
        interrupted,
        last_checkpoint: last_path,
        best_checkpoint: best_path,
    })
}

fn save<M: Module + Clone>(path: &Path, state: &CheckpointState, model: &M, optim: Option<&ModuleOptimizer>) -> Result<()> {
    // burn keeps each BN running-statistics update pending per thread until a sync, and a
    // record reads the synced value: without this, a mid-epoch checkpoint would miss the last
    // batch's update (an epoch-end one is synced by validation already).
    let _ = model.valid();
    let optimizer = match optim {
        Some(o) => o
            .into_bytes()
            .map_err(|e| TrainError::Corrupt { what: "optimizer record", path: path.into(), reason: e.to_string() })?
            .to_vec(),
        None => Vec::new(),
    };
    Checkpoint { state: state.clone(), model: model_bytes(model, path)?, optimizer }.save(path)
}

fn write_manifest(out_dir: &Path, manifest: &RunRecord) -> Result<()> {
    let path = out_dir.join("manifest.json");
    let json = serde_json::to_vec_pretty(manifest)
        .map_err(|e| TrainError::Corrupt { what: "manifest", path: path.clone(), reason: e.to_string() })?;
    write_atomic(&path, &json)
}

/// Validation loss (hard-label BCE, comparable across teacher and student) and mIoU at p > 0.5.
fn validate<T: Task>(task: &mut T, model: &T::Model, val: &[Sample]) -> Result<(f64, f64)> {
    let inference = model.valid();
    let device = inference.devices().first().cloned().unwrap_or_else(Device::flex);
    let mut confusion = Confusion::default();
    let (mut loss_sum, mut pixels) = (0.0f64, 0.0f64);
    for chunk in val.chunks(VAL_BATCH) {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let batch = make_batch(&refs, None, &device)?;
        let logits = task.val_logits(&inference, batch.images.clone())?;
        let valid_count = f64::from(batch.valid.clone().sum().into_scalar::<f32>());
        let loss = bce_with_logits(logits.clone(), batch.labels, batch.valid).into_scalar::<f32>();
        loss_sum += f64::from(loss) * valid_count;
        pixels += valid_count;
        let values = logits.into_data().try_to_vec::<f32>().unwrap_or_default();
        let per = values.len() / chunk.len().max(1);
        for (s, z) in chunk.iter().zip(values.chunks(per)) {
            confusion += Confusion::from_logits(z, &s.mask, 0.5).map_err(|e| TrainError::Sample {
                name: s.name.clone(),
                reason: e.to_string(),
            })?;
        }
    }
    Ok((loss_sum / pixels.max(1.0), Metrics::from_confusion(&confusion).miou))
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;

    use super::*;
    use crate::config::TrainConfig;
    use nanou_data::{INPUT_H, INPUT_W};

    /// `n` samples whose lower half is traversable and greener.
    fn samples(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let mut image = vec![0.0f32; INPUT_H * INPUT_W * 3];
                let mask: Vec<u8> = (0..INPUT_H * INPUT_W).map(|p| u8::from(p / INPUT_W >= INPUT_H / 2)).collect();
                for (p, &m) in mask.iter().enumerate() {
                    image[p * 3 + 1] = if m == 1 { 0.5 } else { -0.5 } + 0.01 * i as f32;
                }
                Sample { image, mask, name: format!("s{i}.png"), sequence: format!("q{}", i % 2) }
            })
            .collect()
    }

    /// The teacher task with NaN from its `train_from`-th training batch (0-based) on, or from
    /// its `val_from`-th validation pass on.
    struct Poisoned {
        train_from: usize,
        val_from: usize,
        trains: usize,
        vals: usize,
    }

    impl Task for Poisoned {
        type Model = BuNet;
        fn train_loss(&mut self, model: &BuNet, batch: &Batch) -> Result<Tensor<1>> {
            let loss = TeacherTask.train_loss(model, batch)?;
            self.trains += 1;
            Ok(if self.trains > self.train_from { loss.mul_scalar(f32::NAN) } else { loss })
        }
        fn val_logits(&mut self, model: &BuNet, images: Tensor<4>) -> Result<Tensor<4>> {
            self.vals += 1;
            let z = model.forward(images);
            Ok(if self.vals > self.val_from { z.mul_scalar(f32::NAN) } else { z })
        }
        fn observers(&self) -> Option<QuantState> {
            None
        }
    }

    fn config() -> TrainConfig {
        let phase = PhaseConfig { epochs: 3, batch_size: 2, lr: 5e-3, weight_decay: 1e-4, early_stop_patience: 10, sample_budget: 0 };
        TrainConfig { teacher_width: 1.0 / 32.0, teacher: phase.clone(), student: phase, ..Default::default() }
    }

    /// Runs 3 teacher epochs on 4 samples (2 batches an epoch) with `task`.
    fn run_with(out: &Path, resume: bool, task: &mut impl Task<Model = BuNet>) -> Result<TrainSummary> {
        let (train, val, config) = (samples(4), samples(2), config());
        let spec = RunSpec {
            config: &config,
            train: &train,
            val: &val,
            out_dir: out,
            device: Device::flex(),
            resume,
            stop: Arc::new(AtomicBool::new(false)),
            data_root: "mem".into(),
        };
        let device = spec.device.clone().autodiff();
        let model = seeded_init(&device, config.seed, || config.teacher_architecture().init(&device))?;
        run(&spec, ModelKind::Teacher, &config.teacher, model, task, &mut |_| {})
    }

    /// Epoch 1 diverges (in training, or in validation): the error names epoch 1 and last.ckpt
    /// with 1 finished epoch; last.ckpt and best.ckpt hold epoch 0 only, load, and the run
    /// resumes from last.ckpt to the end.
    #[test]
    fn a_diverging_epoch_is_never_saved_and_the_named_checkpoint_resumes() {
        for (name, train_from, val_from, what) in [("train", 3, usize::MAX, "training loss of batch 1"), ("val", usize::MAX, 1, "validation loss")] {
            let dir = tempfile::tempdir().unwrap();
            let mut task = Poisoned { train_from, val_from, trains: 0, vals: 0 };
            let err = run_with(dir.path(), false, &mut task).err().unwrap_or_else(|| panic!("{name}: no error"));
            let last = dir.path().join("last.ckpt");
            match &err {
                TrainError::Diverged { epoch: 1, last_good: Some((p, 1)), .. } if p == &last => {}
                other => panic!("{name}: {other}"),
            }
            let text = err.to_string();
            assert!(text.contains("epoch 1") && text.contains(what) && text.contains(&last.display().to_string()), "{name}: {text}");
            for file in ["last.ckpt", "best.ckpt"] {
                let state = Checkpoint::load(&dir.path().join(file)).unwrap().state;
                assert_eq!(state.history.len(), 1, "{name} {file}");
                assert!(state.history.iter().all(|r| r.val_loss.is_finite() && r.train_loss.is_finite()), "{name} {file}");
            }
            load_teacher(&dir.path().join("best.ckpt"), &Device::flex()).unwrap();
            let done = run_with(dir.path(), true, &mut TeacherTask).unwrap();
            assert_eq!(done.epochs_done, 3, "{name}");
        }
    }

    /// A budget of 4 samples on 4 training samples is one epoch of the 3; the run records the
    /// fitted epochs, so resuming it with the same budgeted config is the same run, finished.
    #[test]
    fn the_sample_budget_ends_the_run_early_and_resumes_as_the_same_run() {
        let dir = tempfile::tempdir().unwrap();
        let (train, val) = (samples(4), samples(2));
        let mut config = config();
        config.teacher.sample_budget = 4;
        let spec = |resume| RunSpec {
            config: &config,
            train: &train,
            val: &val,
            out_dir: dir.path(),
            device: Device::flex(),
            resume,
            stop: Arc::new(AtomicBool::new(false)),
            data_root: "mem".into(),
        };
        assert_eq!(train_teacher(&spec(false), &mut |_| {}).unwrap().epochs_done, 1);
        let state = Checkpoint::load(&dir.path().join("last.ckpt")).unwrap().state;
        assert_eq!((state.manifest.config["teacher"]["epochs"].as_u64(), state.finished), (Some(1), true));
        assert_eq!(train_teacher(&spec(true), &mut |_| {}).unwrap().epochs_done, 1);
    }

    /// Divergence in the first epoch: no checkpoint exists, and the error says so.
    #[test]
    fn divergence_before_any_finished_epoch_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let err = run_with(dir.path(), false, &mut Poisoned { train_from: usize::MAX, val_from: 0, trains: 0, vals: 0 }).err().unwrap();
        assert!(matches!(err, TrainError::Diverged { epoch: 0, last_good: None, .. }), "{err}");
        assert!(err.to_string().contains("no checkpoint"), "{err}");
        assert!(!dir.path().join("last.ckpt").exists() && !dir.path().join("best.ckpt").exists());
    }
}
