//! End-to-end smoke test: tiny teacher, then QAD student, on synthetic data; the artefacts
//! load back and the student exports.

mod synthetic;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use burn::prelude::*;
use nanou_train::config::PhaseConfig;
use nanou_train::export::export_student;
use nanou_train::{Checkpoint, ModelKind, RunSpec, TrainConfig, load_student, train_student, train_teacher};

fn quick_config() -> TrainConfig {
    synthetic::quick_config("test", 3, 8)
}

#[test]
fn teacher_then_student_trains_checkpoints_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let (train, val) = (synthetic::samples(16, 1), synthetic::samples(8, 2));
    let config = quick_config();
    let teacher_dir = dir.path().join("teacher");
    let mut epochs_seen = 0;
    let t = train_teacher(&synthetic::run_spec(&config, &train, &val, &teacher_dir), &mut |e| {
        if let nanou_train::Event::Epoch(r) = e {
            assert!(r.train_loss.is_finite() && r.val_loss.is_finite());
            epochs_seen += 1;
        }
    })
    .unwrap();
    assert_eq!((t.epochs_done, epochs_seen), (3, 3));
    assert!(t.best_checkpoint.exists() && t.last_checkpoint.exists());
    for f in ["metrics.csv", "manifest.json"] {
        assert!(teacher_dir.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(teacher_dir.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    let ckpt = Checkpoint::load(&t.last_checkpoint).unwrap();
    assert_eq!(ckpt.state.kind, ModelKind::Teacher);
    assert!(ckpt.state.finished && !ckpt.optimizer.is_empty());
    assert_eq!(ckpt.state.manifest.seed, 42);

    let student_dir = dir.path().join("student");
    let s = train_student(&synthetic::run_spec(&config, &train, &val, &student_dir), &t.best_checkpoint, &mut |_| {}).unwrap();
    assert_eq!(s.epochs_done, 3);
    let history = Checkpoint::load(&s.last_checkpoint).unwrap().state.history;
    // Learns the synthetic task: the training loss falls over three epochs.
    assert!(history[2].train_loss < history[0].train_loss, "{history:?}");
    let (student, quant) = load_student(&s.best_checkpoint, &Device::flex()).unwrap();
    let export = export_student(&student, &quant).unwrap();
    assert_eq!(export.ops.len(), 35);
    // A student checkpoint is not a teacher.
    let other = dir.path().join("x");
    assert!(train_student(&synthetic::run_spec(&config, &train, &val, &other), &s.best_checkpoint, &mut |_| {}).is_err());
}

#[test]
fn non_finite_loss_stops_with_a_clear_error_and_writes_no_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let mut train = synthetic::samples(4, 5);
    train[0].image[10] = f32::NAN;
    train[1].image[10] = f32::NAN;
    train[2].image[10] = f32::NAN;
    train[3].image[10] = f32::NAN;
    let val = synthetic::samples(2, 6);
    let config = TrainConfig { teacher: PhaseConfig { epochs: 1, batch_size: 4, ..PhaseConfig::teacher() }, ..quick_config() };
    let spec = RunSpec {
        config: &config,
        train: &train,
        val: &val,
        out_dir: dir.path(),
        device: Device::flex(),
        resume: false,
        stop: Arc::new(AtomicBool::new(false)),
        data_root: "synthetic".into(),
    };
    let err = train_teacher(&spec, &mut |_| {}).unwrap_err();
    assert!(matches!(err, nanou_train::TrainError::Diverged { epoch: 0, last_good: None, .. }), "{err}");
    assert!(err.to_string().contains("training loss of batch 0"), "{err}");
    assert!(!dir.path().join("last.ckpt").exists());
}
