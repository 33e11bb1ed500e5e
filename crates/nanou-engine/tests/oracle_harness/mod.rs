//! Shared test harness: run `tests/oracle/oracle.py` on a job list in ONE process and compare
//! byte outputs (the oracle lookup and the seeded RNG come from `nanou_testkit`).
#![allow(dead_code, unused_imports)] // each test binary uses a different subset

use std::path::{Path, PathBuf};
use std::process::Command;

use nanou_engine::npy::NpyArray;

// Where the oracle and the fixtures are, and the seeded generator: shared with other crates.
pub use nanou_testkit::{Rng, oracle_python, workspace_root};

/// A fresh scratch directory for one test.
pub fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("nanou-engine-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// One oracle job: a model and a batch input file.
pub struct Job {
    pub model: PathBuf,
    pub input: PathBuf,
    pub tflm: bool,
}

/// What the oracles produced for one job.
pub struct JobOutput {
    /// LiteRT BUILTIN_REF output, or the oracle's error message.
    pub litert: Result<NpyArray, String>,
    /// TFLM output (`None` when not asked), or its error message.
    pub tflm: Option<Result<NpyArray, String>>,
}

/// Runs all jobs in one Python process.
pub fn run_oracle(python: &Path, dir: &Path, jobs: &[Job]) -> Vec<JobOutput> {
    let mut list = Vec::new();
    for (i, j) in jobs.iter().enumerate() {
        let mut o = serde_json::json!({
            "model": j.model, "input": j.input,
            "litert": dir.join(format!("job{i}.litert.npy")),
        });
        if j.tflm {
            o["tflm"] = serde_json::json!(dir.join(format!("job{i}.tflm.npy")));
        }
        list.push(o);
    }
    let jobs_path = dir.join("jobs.json");
    std::fs::write(
        &jobs_path,
        serde_json::to_vec(&serde_json::json!({ "jobs": list })).unwrap(),
    )
    .unwrap();
    let script = workspace_root().join("tests/oracle/oracle.py");
    let status = Command::new(python)
        .arg(&script)
        .arg(&jobs_path)
        .status()
        .expect("start oracle python");
    assert!(
        status.success(),
        "oracle.py failed ({status}) on {}",
        jobs_path.display()
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("jobs.json.results.json")).unwrap())
            .unwrap();
    let load = |status: &serde_json::Value, path: PathBuf| -> Result<NpyArray, String> {
        match status.as_str() {
            Some("ok") => NpyArray::read(&path).map_err(|e| e.to_string()),
            other => Err(other.unwrap_or("missing result").to_string()),
        }
    };
    results["results"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, r)| JobOutput {
            litert: load(&r["litert"], dir.join(format!("job{i}.litert.npy"))),
            tflm: jobs[i]
                .tflm
                .then(|| load(&r["tflm"], dir.join(format!("job{i}.tflm.npy")))),
        })
        .collect()
}

/// Count of differing bytes and the largest difference in LSB (int8 view).
pub fn diff(ours: &[u8], theirs: &[u8]) -> (usize, i32) {
    assert_eq!(ours.len(), theirs.len(), "output sizes differ");
    ours.iter()
        .zip(theirs)
        .filter(|(a, b)| a != b)
        .fold((0, 0), |(n, m), (&a, &b)| {
            (n + 1, m.max(((a as i8) as i32 - (b as i8) as i32).abs()))
        })
}

/// Runs `f` once on every SIMD build of the kernels this CPU has (portable first) and returns
/// the common output, or which level differed from the portable build. The level is
/// process-global: each test binary using this has a single test. Leaves the best level set.
pub fn on_every_simd_level<T: PartialEq>(mut f: impl FnMut() -> T) -> Result<T, String> {
    let mut first: Option<T> = None;
    for level in nanou_kernels::simd_levels() {
        nanou_kernels::set_simd_level(level).expect("a listed level");
        let y = f();
        match &first {
            None => first = Some(y),
            Some(want) if *want != y => {
                nanou_kernels::set_simd_level(nanou_kernels::best_simd_level()).expect("best level");
                return Err(format!("the {} build differs from the portable build", level.name()));
            }
            Some(_) => {}
        }
    }
    Ok(first.expect("the portable level is always listed"))
}
