//! Kill-and-resume: stopping after an epoch, or in the middle of one, and resuming gives the
//! same run as never stopping (same seed), bit for bit in losses, metrics and observers.

mod synthetic;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use burn::prelude::*;
use nanou_train::config::{AugmentConfig, PhaseConfig};
use nanou_train::{Checkpoint, Event, RunSpec, TrainConfig, train_student, train_teacher};

fn config() -> TrainConfig {
    let phase = PhaseConfig { epochs: 3, batch_size: 6, lr: 5e-3, weight_decay: 1e-4, early_stop_patience: 10 };
    TrainConfig {
        teacher_width: 1.0 / 32.0,
        teacher: PhaseConfig { epochs: 1, ..phase.clone() },
        student: phase,
        augment: AugmentConfig::default(),
        observer_momentum: 0.1,
        ..Default::default()
    }
}

/// Runs the student; `stop_at` = (epoch, batch) after which the stop flag is raised.
fn student_run(out: &Path, teacher: &Path, stop_at: Option<(usize, usize)>, resume: bool) -> nanou_train::TrainSummary {
    let (train, val) = (synthetic::samples(14, 3), synthetic::samples(6, 4));
    let config = config();
    let stop = Arc::new(AtomicBool::new(false));
    let spec = RunSpec {
        config: &config,
        train: &train,
        val: &val,
        out_dir: out,
        device: Device::flex(),
        resume,
        stop: stop.clone(),
        data_root: "synthetic".into(),
    };
    train_student(&spec, teacher, &mut |e| {
        if let (Event::Batch { epoch, batch, .. }, Some(at)) = (e, stop_at)
            && (*epoch, *batch) == at
        {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap()
}

#[test]
fn resume_after_an_epoch_equals_the_uninterrupted_run() {
    resumed_runs_equal_the_uninterrupted_run(&[("after_epoch", (0, 2))]);
}

#[test]
fn resume_mid_epoch_equals_the_uninterrupted_run() {
    resumed_runs_equal_the_uninterrupted_run(&[("mid_epoch", (1, 0))]);
}

fn resumed_runs_equal_the_uninterrupted_run(stops: &[(&str, (usize, usize))]) {
    let dir = tempfile::tempdir().unwrap();
    let (train, val) = (synthetic::samples(14, 3), synthetic::samples(6, 4));
    let config = config();
    let teacher_dir = dir.path().join("teacher");
    let spec = RunSpec {
        config: &config,
        train: &train,
        val: &val,
        out_dir: &teacher_dir,
        device: Device::flex(),
        resume: false,
        stop: Arc::new(AtomicBool::new(false)),
        data_root: "synthetic".into(),
    };
    let teacher = train_teacher(&spec, &mut |_| {}).unwrap().best_checkpoint;

    let full = dir.path().join("full");
    assert!(!student_run(&full, &teacher, None, false).interrupted);

    // E.g. stop at the end of epoch 0 (last batch of 3), or in the middle of epoch 1.
    for &(name, at) in stops {
        let out = dir.path().join(name);
        let first = student_run(&out, &teacher, Some(at), false);
        assert!(first.interrupted, "{name}");
        let done = student_run(&out, &teacher, None, true);
        assert!(!done.interrupted && done.epochs_done == 3, "{name}");
        let a = Checkpoint::load(&full.join("last.ckpt")).unwrap().state;
        let b = Checkpoint::load(&out.join("last.ckpt")).unwrap().state;
        for (ra, rb) in a.history.iter().zip(&b.history) {
            assert_eq!(ra.train_loss.to_bits(), rb.train_loss.to_bits(), "{name} epoch {}", ra.epoch);
            assert_eq!(ra.val_loss.to_bits(), rb.val_loss.to_bits(), "{name} epoch {}", ra.epoch);
            assert_eq!(ra.val_miou.to_bits(), rb.val_miou.to_bits(), "{name} epoch {}", ra.epoch);
        }
        assert_eq!(a.history.len(), b.history.len());
        assert_eq!(a.observers, b.observers, "{name}");
        assert_eq!(a.scheduler, b.scheduler, "{name}");
        assert_eq!(a.early_stopping, b.early_stopping, "{name}");
    }
}
