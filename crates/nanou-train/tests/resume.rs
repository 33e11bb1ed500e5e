//! Kill-and-resume: stopping after an epoch, or in the middle of one, and resuming gives the
//! same run as never stopping (same seed), bit for bit in losses, metrics and observers; so does
//! resuming a finished run with a larger epoch limit, and so does a best-of-restarts run.

mod synthetic;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use burn::prelude::*;
use nanou_train::config::{PhaseConfig, RestartConfig};
use nanou_train::run::schedule::{ScheduleConfig, ScheduleKind};
use nanou_train::{Checkpoint, Event, RunSpec, TrainConfig, train_student, train_teacher};

fn config(student_epochs: usize) -> TrainConfig {
    let phase = PhaseConfig { epochs: student_epochs, batch_size: 6, lr: 5e-3, weight_decay: 1e-4, early_stop_patience: 10, sample_budget: 0 };
    TrainConfig {
        teacher_width: 1.0 / 32.0,
        teacher: PhaseConfig { epochs: 1, ..phase.clone() },
        student: phase,
        observer_momentum: 0.1,
        ..Default::default()
    }
}

/// Runs the student for `epochs` in all; `stop_at` = (epoch, batch) after which the stop flag is
/// raised.
fn student_run(out: &Path, teacher: &Path, epochs: usize, stop_at: Option<(usize, usize)>, resume: bool) -> nanou_train::TrainSummary {
    let at = |e: &Event| matches!((e, stop_at), (Event::Batch { epoch, batch, .. }, Some(at)) if (*epoch, *batch) == at);
    student_run_with(out, teacher, &config(epochs), resume, at)
}

/// Runs the student with `config`, raising the stop flag after the event for which `stop_after`
/// says so.
fn student_run_with(
    out: &Path,
    teacher: &Path,
    config: &TrainConfig,
    resume: bool,
    mut stop_after: impl FnMut(&Event) -> bool,
) -> nanou_train::TrainSummary {
    let (train, val) = (synthetic::samples(14, 3), synthetic::samples(6, 4));
    let stop = Arc::new(AtomicBool::new(false));
    let spec = RunSpec {
        config,
        train: &train,
        val: &val,
        out_dir: out,
        device: Device::flex(),
        resume,
        stop: stop.clone(),
        data_root: "synthetic".into(),
    };
    train_student(&spec, teacher, &mut |e| {
        if stop_after(e) {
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

#[test]
fn resuming_a_finished_run_with_more_epochs_equals_the_longer_run() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = teacher_run(dir.path());
    // The plateau schedule depends only on the epochs run so far; the cosine one on its horizon,
    // which a run meant to be extended pins (restart candidates do the same).
    let plateau = |epochs| TrainConfig { schedule: ScheduleConfig { kind: ScheduleKind::Plateau, ..Default::default() }, ..config(epochs) };
    let pinned = |epochs| TrainConfig { schedule: ScheduleConfig { horizon_epochs: 3, ..config(epochs).schedule }, ..config(epochs) };
    for (name, schedule) in [("plateau", &plateau as &dyn Fn(usize) -> TrainConfig), ("cosine", &pinned)] {
        let full = dir.path().join(format!("full-{name}"));
        student_run_with(&full, &teacher, &schedule(3), false, |_| false);
        let out = dir.path().join(format!("extended-{name}"));
        assert_eq!(student_run_with(&out, &teacher, &schedule(2), false, |_| false).epochs_done, 2);
        assert_eq!(student_run_with(&out, &teacher, &schedule(3), true, |_| false).epochs_done, 3);
        assert_same_run(&full, &out, name);
    }
}

/// Best of two one-epoch starts, continued to three epochs: the result is the plain run of the
/// chosen seed, the chosen seed is the candidate with the better validation mIoU, and an
/// interruption inside the second candidate resumes to the same result, also in the folder of
/// an older run.
#[test]
fn best_of_restarts_continues_the_best_candidate_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let teacher = teacher_run(dir.path());
    let mut best_of = config(3);
    best_of.restarts = RestartConfig { count: 2, epochs: 1 };

    let out = dir.path().join("best_of");
    let summary = student_run_with(&out, &teacher, &best_of, false, |_| false);
    assert_eq!(summary.epochs_done, 3);
    let record: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("restarts.json")).unwrap()).unwrap();
    let chosen = record["chosen_seed"].as_u64().unwrap();
    let candidate_miou = |seed: u64| {
        let state = Checkpoint::load(&out.join(format!("restarts/seed-{seed}/last.ckpt"))).unwrap().state;
        assert_eq!((state.seed, state.history.len()), (seed, 1));
        state.history[0].val_miou
    };
    let (first, second) = (candidate_miou(best_of.seed), candidate_miou(best_of.seed + 1));
    assert_eq!(chosen, if second > first { best_of.seed + 1 } else { best_of.seed });

    let plain = dir.path().join("plain");
    student_run_with(&plain, &teacher, &TrainConfig { seed: chosen, ..config(3) }, false, |_| false);
    assert_same_run(&plain, &out, "best of 2");

    // In the folder of an older, plain run: its last.ckpt must not pass for the chosen one.
    let resumed = dir.path().join("resumed");
    student_run(&resumed, &teacher, 1, None, false);
    let mut in_second = false;
    let stop_in_second = |e: &Event| {
        in_second |= matches!(e, Event::Candidate { index: 1, .. });
        in_second && matches!(e, Event::Batch { batch: 0, .. })
    };
    assert!(student_run_with(&resumed, &teacher, &best_of, false, stop_in_second).interrupted);
    assert!(!resumed.join("restarts.json").exists(), "no winner before both candidates finish");
    student_run_with(&resumed, &teacher, &best_of, true, |_| false);
    assert_same_run(&out, &resumed, "best of 2, resumed");
}

fn teacher_run(dir: &Path) -> std::path::PathBuf {
    let (train, val) = (synthetic::samples(14, 3), synthetic::samples(6, 4));
    let config = config(3);
    let teacher_dir = dir.join("teacher");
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
    train_teacher(&spec, &mut |_| {}).unwrap().best_checkpoint
}

fn resumed_runs_equal_the_uninterrupted_run(stops: &[(&str, (usize, usize))]) {
    let dir = tempfile::tempdir().unwrap();
    let teacher = teacher_run(dir.path());
    let full = dir.path().join("full");
    assert!(!student_run(&full, &teacher, 3, None, false).interrupted);

    // E.g. stop at the end of epoch 0 (last batch of 3), or in the middle of epoch 1.
    for &(name, at) in stops {
        let out = dir.path().join(name);
        let first = student_run(&out, &teacher, 3, Some(at), false);
        assert!(first.interrupted, "{name}");
        let done = student_run(&out, &teacher, 3, None, true);
        assert!(!done.interrupted && done.epochs_done == 3, "{name}");
        assert_same_run(&full, &out, name);
    }
}

/// The two runs' last checkpoints agree bit for bit in history, observers and schedules.
fn assert_same_run(full: &Path, out: &Path, name: &str) {
    let a = Checkpoint::load(&full.join("last.ckpt")).unwrap().state;
    let b = Checkpoint::load(&out.join("last.ckpt")).unwrap().state;
    for (ra, rb) in a.history.iter().zip(&b.history) {
        assert_eq!(ra.train_loss.to_bits(), rb.train_loss.to_bits(), "{name} epoch {}", ra.epoch);
        assert_eq!(ra.val_loss.to_bits(), rb.val_loss.to_bits(), "{name} epoch {}", ra.epoch);
        assert_eq!(ra.val_miou.to_bits(), rb.val_miou.to_bits(), "{name} epoch {}", ra.epoch);
    }
    assert_eq!(a.history.len(), b.history.len(), "{name}");
    assert_eq!(a.observers, b.observers, "{name}");
    assert_eq!(a.scheduler, b.scheduler, "{name}");
    assert_eq!(a.early_stopping, b.early_stopping, "{name}");
}
