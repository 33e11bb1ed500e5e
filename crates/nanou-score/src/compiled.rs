//! The "student INT8 compiled engine" row: builds the `nanou-compiled` host binary with the
//! exported model compiled in by `nanou_macros::model!` (the expansion the firmware uses), runs
//! it over the same int8 inputs as the host engine, and scores it against that engine.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, bail};
use nanou_data::Sample;
use nanou_engine::npy::NpyArray;
use nanou_eval::Agreement;
use nanou_io::{IfOccupied, StagedDir};

use crate::engine::{EngineRun, score_int8};
use crate::oracle::workspace_root;
use crate::outcome::Outcome;

/// Outputs of the compiled engine for `n` stacked inputs `xs`, or `Err(note)` when it cannot
/// be built here (no source checkout or no cargo: an installed binary on its own).
pub fn run_compiled(model: &Path, xs: &[i8], n: usize) -> anyhow::Result<Result<Vec<i8>, String>> {
    let manifest = workspace_root().join("Cargo.toml");
    if !workspace_root().join("crates/nanou-compiled/Cargo.toml").is_file() {
        return Ok(Err(format!("no source checkout at {} to compile the model into", workspace_root().display())));
    }
    let dir = scratch_beside(model)?;
    let model = model.canonicalize().with_context(|| format!("resolving {}", model.display()))?;
    let (input, output) = (dir.path().join("x.npy"), dir.path().join("y.npy"));
    NpyArray::from_i8(vec![n, xs.len() / n.max(1)], xs).write(&input)?;
    // `cargo run` recompiles only the small crate whose macro expansion changed.
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(&cargo)
        .args(["run", "--release", "--quiet", "-p", "nanou-compiled", "--manifest-path"])
        .arg(&manifest)
        .arg("--")
        .args([&input, &output])
        .env("NANOU_MODEL", &model)
        .status();
    let status = match status {
        Ok(s) => s,
        Err(e) => return Ok(Err(format!("cannot start cargo ({e}) to build the compiled engine"))),
    };
    if !status.success() {
        bail!("building or running the compiled engine for {} failed ({status})", model.display());
    }
    let ys = NpyArray::read(&output)?.as_i8().context("compiled engine output is not int8")?;
    Ok(Ok(ys))
}

/// A scratch folder for the engine's input and output beside `model` as given (the pipeline's
/// run folder, which its lock makes ours), or in the system's temporary folder where that is
/// not writable. A staged folder that is never published is removed when dropped, and one that
/// a killed run left behind is removed by the next start there, so none piles up in /tmp.
fn scratch_beside(model: &Path) -> anyhow::Result<StagedDir> {
    const NAME: &str = "compiled-engine-io";
    StagedDir::new(&model.with_file_name(NAME), IfOccupied::Refuse)
        .or_else(|_| StagedDir::new(&std::env::temp_dir().join(NAME), IfOccupied::Refuse))
        .context("creating a scratch folder for the compiled engine's input and output")
}

/// Scores the compiled engine on `samples` as `kind`, with its agreement with the host engine's
/// `host` run on the same samples, or says why it could not be built.
pub fn compiled_agreement(kind: &str, model: &Path, samples: &[Sample], host: &EngineRun, threshold: f32) -> anyhow::Result<Result<(Outcome, Agreement), String>> {
    let ys = match run_compiled(model, &host.inputs, samples.len())? {
        Ok(ys) => ys,
        Err(note) => return Ok(Err(note)),
    };
    let agreement = Agreement::compare(&ys, &host.outputs)?;
    let outcome = score_int8(kind, model, samples, &ys, host.output_q, threshold)?;
    Ok(Ok((outcome, agreement)))
}
