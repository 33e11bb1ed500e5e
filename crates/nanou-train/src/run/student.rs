//! Student training's entry points: one run from a fresh or an init student, or the best of
//! several fresh starts ([`crate::run::restarts`]).

use std::path::Path;

use crate::error::Result;
use crate::run::freeze::StudentInit;
use crate::run::restarts::train_best_of;
use crate::run::spec::{Event, RunSpec, TrainSummary};
use crate::run::trainer::train_one_student;

/// Trains the Nano-U student by QAD from a trained teacher (loaded from `teacher_ckpt`).
pub fn train_student(spec: &RunSpec<'_>, teacher_ckpt: &Path, events: &mut dyn FnMut(&Event)) -> Result<TrainSummary> {
    train_student_from(spec, teacher_ckpt, None, events)
}

/// [`train_student`], starting from `init` (a trained student's weights and observers, with
/// its leading stages frozen as `init.freeze` says) instead of a fresh model. On `resume` the
/// weights come from `last.ckpt`; pass the same `init` so the same stages stay frozen.
/// A fresh student (`init` = `None`) with `restarts.count > 1` is the best of several starts
/// ([`crate::run::restarts`]).
pub fn train_student_from(
    spec: &RunSpec<'_>,
    teacher_ckpt: &Path,
    init: Option<&StudentInit<'_>>,
    events: &mut dyn FnMut(&Event),
) -> Result<TrainSummary> {
    spec.config.validate()?;
    let config = spec.config.fitted_to(spec.train.len());
    let spec = &spec.with(&config, spec.out_dir, spec.resume);
    if init.is_none() && spec.config.restarts.count > 1 {
        return train_best_of(spec, teacher_ckpt, events);
    }
    train_one_student(spec, teacher_ckpt, init, events)
}
