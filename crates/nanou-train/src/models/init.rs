//! Seeded model construction under one process-wide lock.
//!
//! burn draws initial weights from a generator shared by every thread of the process, and only
//! when a parameter is first read (its initialisers are lazy). A seeded run is reproducible only
//! if no other seeded run draws between its `seed` and its last draw, so training builds and
//! fully initialises its model through [`seeded_init`]: two trainings in one process (parallel
//! tests, a library user) then start from the same weights as when alone. Models built only to
//! load a checkpoint never draw: loading replaces the lazy parameters before they are read.

use std::sync::{Mutex, PoisonError};

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;

static INIT: Mutex<()> = Mutex::new(());

/// Seeds `device` and runs `init` holding the initialisation lock, drawing every lazily
/// initialised parameter before releasing it.
pub fn seeded_init<M: Module, E>(device: &Device, seed: u64, init: impl FnOnce() -> Result<M, E>) -> Result<M, E> {
    let _guard = INIT.lock().unwrap_or_else(PoisonError::into_inner);
    device.seed(seed);
    let model = init()?;
    model.visit(&mut Materialize);
    Ok(model)
}

/// Reads every float parameter once, which runs its pending initialiser.
struct Materialize;

impl ModuleVisitor for Materialize {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let _ = param.val();
    }
}

