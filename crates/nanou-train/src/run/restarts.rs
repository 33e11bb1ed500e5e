//! Best of several starts for a fresh student.
//!
//! A 4,212-parameter student's result depends on its seed more than on any setting tried
//! (bench/README.md: the same preset ends at 0.77 or 0.89 validation mIoU), and the good starts
//! already lead after a few epochs. So `[restarts] count = K` trains K candidates from seeds
//! `seed, seed + 1, …` for `restarts.epochs` epochs each, under `OUT/restarts/seed-N/`, keeps
//! the one with the best validation metric and continues it in `OUT` to the full epoch count.
//! The result is the very run that seed alone would have given (a finished run resumed with a
//! larger epoch limit goes on bit-exactly), chosen on validation only.
//!
//! Every step resumes: candidates from their own checkpoints, and once the winner is copied to
//! `OUT` (`OUT/restarts.json` written) the run resumes from `OUT/last.ckpt` like any other.

use std::path::Path;

use serde::Serialize;

use crate::store::atomic_write::write_atomic;
use crate::config::{PhaseConfig, SelectBy, TrainConfig};
use crate::error::{Result, TrainError};
use crate::run::schedule::ScheduleConfig;
use crate::run::spec::{Event, RunSpec, TrainSummary};
use crate::run::trainer::train_one_student;

/// One candidate's outcome, as `OUT/restarts.json` records it.
#[derive(Clone, Debug, Serialize)]
struct Candidate {
    seed: u64,
    best_epoch: Option<usize>,
    best_metric: Option<f64>,
}

/// Trains the candidates (or resumes them), then continues the best; see the module docs.
pub fn train_best_of(spec: &RunSpec<'_>, teacher_ckpt: &Path, events: &mut dyn FnMut(&Event)) -> Result<TrainSummary> {
    let config = spec.config;
    let record = spec.out_dir.join(RECORD);
    if spec.resume && record.is_file() {
        // The winner was chosen and copied before the interruption: it goes on with its own seed.
        let chosen = TrainConfig { seed: chosen_seed(&record)?, schedule: pinned_schedule(config), ..config.clone() };
        return train_one_student(&spec.with(&chosen, spec.out_dir, true), teacher_ckpt, None, events);
    }
    if !spec.resume {
        // A fresh run in an old run's folder: its record must not pass for this run's choice.
        match std::fs::remove_file(&record) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(TrainError::Io { op: "remove stale restart record", path: record, source: e });
            }
            _ => {}
        }
    }
    let count = config.restarts.count;
    // A candidate trains no longer than the run it is a start of (a large set's budget may
    // leave the run fewer epochs than `restarts.epochs`).
    let probe_epochs = config.restarts.epochs.min(config.student.epochs);
    let mut candidates = Vec::with_capacity(count);
    for index in 0..count {
        let seed = config.seed + index as u64;
        events(&Event::Candidate { seed, index, count, epochs: probe_epochs });
        let dir = candidate_dir(spec.out_dir, seed);
        let probe = TrainConfig {
            seed,
            student: PhaseConfig { epochs: probe_epochs, ..config.student.clone() },
            schedule: pinned_schedule(config),
            ..config.clone()
        };
        let summary = train_one_student(&spec.with(&probe, &dir, spec.resume && dir.join("last.ckpt").is_file()), teacher_ckpt, None, events)?;
        if summary.interrupted {
            return Ok(summary);
        }
        candidates.push(Candidate { seed, best_epoch: summary.best_epoch, best_metric: summary.best_metric });
    }
    let winner = best(&candidates, config.select_by).ok_or_else(|| TrainError::Config {
        field: "restarts",
        reason: "no candidate finished an epoch".into(),
    })?;
    events(&Event::Chosen { seed: winner.seed, metric: winner.best_metric.unwrap_or(f64::NAN), epochs: config.student.epochs });
    adopt(spec.out_dir, &candidate_dir(spec.out_dir, winner.seed), &candidates, winner.seed)?;
    let chosen = TrainConfig { seed: winner.seed, schedule: pinned_schedule(config), ..config.clone() };
    train_one_student(&spec.with(&chosen, spec.out_dir, true), teacher_ckpt, None, events)
}

/// `OUT/restarts.json`: the candidates and the choice, written once the winner is in `OUT`.
const RECORD: &str = "restarts.json";

/// The schedule of candidates and continuation alike: its horizon is the full run's, so that a
/// candidate's few epochs follow the very rates the continued run goes on from.
fn pinned_schedule(config: &TrainConfig) -> ScheduleConfig {
    ScheduleConfig { horizon_epochs: config.schedule.horizon(config.student.epochs), ..config.schedule.clone() }
}

/// The seed `OUT/restarts.json` records as chosen.
fn chosen_seed(record: &Path) -> Result<u64> {
    let corrupt = |reason: String| TrainError::Corrupt { what: "restart record", path: record.into(), reason };
    let bytes = std::fs::read(record).map_err(|source| TrainError::Io { op: "read restart record", path: record.into(), source })?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| corrupt(e.to_string()))?;
    v["chosen_seed"].as_u64().ok_or_else(|| corrupt("no chosen_seed".into()))
}

fn candidate_dir(out: &Path, seed: u64) -> std::path::PathBuf {
    out.join("restarts").join(format!("seed-{seed}"))
}

/// The candidate with the best selection metric; the earliest seed wins ties, and unfinished
/// or non-finite candidates never win.
fn best(candidates: &[Candidate], select_by: SelectBy) -> Option<&Candidate> {
    let goal = select_by.goal();
    let mut best: Option<(&Candidate, f64)> = None;
    for c in candidates {
        if let Some(m) = c.best_metric.filter(|m| m.is_finite())
            && best.is_none_or(|(_, b)| goal.better(m, b))
        {
            best = Some((c, m));
        }
    }
    best.map(|(c, _)| c)
}

/// Copies the winner's files into `out`, then writes the record: its presence means "chosen".
fn adopt(out: &Path, from: &Path, candidates: &[Candidate], seed: u64) -> Result<()> {
    for name in ["metrics.csv", "best.ckpt", "last.ckpt"] {
        let src = from.join(name);
        let bytes = std::fs::read(&src).map_err(|source| TrainError::Io { op: "read restart candidate", path: src, source })?;
        write_atomic(&out.join(name), &bytes)?;
    }
    let record = serde_json::json!({ "chosen_seed": seed, "candidates": candidates });
    write_atomic(&out.join(RECORD), format!("{record:#}\n").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(seed: u64, m: Option<f64>) -> Candidate {
        Candidate { seed, best_epoch: m.map(|_| 0), best_metric: m }
    }

    #[test]
    fn best_follows_the_selection_goal_and_skips_unfinished_candidates() {
        let cs = [c(1, Some(0.7)), c(2, None), c(3, Some(0.8)), c(4, Some(f64::NAN)), c(5, Some(0.6))];
        assert_eq!(best(&cs, SelectBy::ValMiou).map(|c| c.seed), Some(3));
        assert_eq!(best(&cs, SelectBy::ValLoss).map(|c| c.seed), Some(5));
        assert_eq!(best(&[c(7, Some(0.5)), c(8, Some(0.5))], SelectBy::ValMiou).map(|c| c.seed), Some(7));
        assert!(best(&[c(1, None)], SelectBy::ValMiou).is_none());
    }
}
