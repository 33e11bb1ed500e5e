//! The host engine's int8 outputs against LiteRT BUILTIN_REF on the same inputs.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, bail};
use nanou_engine::npy::NpyArray;
use nanou_eval::Agreement;
use nanou_tflite::contract::{INPUT_H, INPUT_W};

use crate::oracle::{Oracle, find_oracle};

/// Runs LiteRT BUILTIN_REF on the `n` stacked int8 inputs `xs` and compares its outputs with
/// `ys`. `Ok(Err(note))` when the oracle is absent.
pub fn litert_agreement(model: &Path, xs: &[i8], ys: &[i8], n: usize) -> anyhow::Result<Result<Agreement, String>> {
    let Oracle { python: py, script } = match find_oracle() {
        Ok(oracle) => oracle,
        Err(note) => return Ok(Err(note)),
    };
    let dir = std::env::temp_dir().join(format!("nanou-eval-oracle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let input = dir.join("x.npy");
    NpyArray::from_i8(vec![n, INPUT_H, INPUT_W, 3], xs).write(&input).with_context(|| format!("writing {}", input.display()))?;
    let out = dir.join("y.litert.npy");
    let model = model.canonicalize().with_context(|| format!("resolving {}", model.display()))?;
    let jobs = dir.join("jobs.json");
    std::fs::write(&jobs, serde_json::to_vec(&serde_json::json!({"jobs": [{"model": model, "input": input, "litert": out}]}))?)
        .with_context(|| format!("writing {}", jobs.display()))?;
    let status = Command::new(&py).arg(&script).arg(&jobs).status().with_context(|| format!("starting {}", py.display()))?;
    if !status.success() {
        bail!("oracle {} failed ({status})", script.display());
    }
    let results_file = dir.join("jobs.json.results.json");
    let read_results = || -> anyhow::Result<serde_json::Value> { Ok(serde_json::from_slice(&std::fs::read(&results_file)?)?) };
    let results = read_results().with_context(|| format!("oracle {} exited 0 without readable results in {}", script.display(), results_file.display()))?;
    let verdict = results["results"][0]["litert"].as_str().unwrap_or("missing result").to_string();
    if verdict != "ok" {
        bail!("LiteRT BUILTIN_REF could not run {}: {verdict}", model.display());
    }
    let reference = NpyArray::read(&out).with_context(|| format!("reading {}", out.display()))?.as_i8().context("LiteRT output is not int8")?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Ok(Agreement::compare(ys, &reference)?))
}
