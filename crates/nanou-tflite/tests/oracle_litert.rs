//! Files the writer produces load in LiteRT (reference kernels) and in TFLM and compute the
//! same outputs as the original converter-written files, on random inputs.
//! Oracle: `tests/oracle/compare_models.py` in the project venv.

use std::process::Command;

mod support;

use nanou_tflite::{read_file, validate, write};

fn rewrite_matches_original(name: &str) {
    let Some(python) = support::oracle_python(&format!("rewritten {name} vs LiteRT/TFLM")) else {
        return;
    };
    let original = support::model_path(name);
    let graph = read_file(&original).unwrap();
    // One folder per test: tests run in parallel and each removes its own.
    let dir =
        std::env::temp_dir().join(format!("nanou-tflite-oracle-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rewritten = dir.join(format!("{name}.tflite"));
    std::fs::write(&rewritten, write(&graph).unwrap()).unwrap();

    let script = support::oracle_script("compare_models.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&original)
        .arg(&rewritten)
        .args(["--inputs", "3", "--seed", "7"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let _ = std::fs::remove_dir_all(&dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{name}: oracle reports a difference or a load failure\nstdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("\"litert_differing\": 0"), "{stdout}");
    assert!(stdout.contains("\"tflm_differing\": 0"), "{stdout}");
    assert!(stdout.contains("\"output_elements\": 14400"), "{stdout}");
}

#[test]
fn rewritten_tinyagri_matches_original_in_litert_and_tflm() {
    rewrite_matches_original("TinyAgri");
}

#[test]
fn rewritten_botanic_garden_matches_original_in_litert_and_tflm() {
    rewrite_matches_original("BotanicGarden");
}

#[test]
fn hand_built_graph_written_from_scratch_runs_alike_in_litert_and_tflm() {
    // No converter-written original and no min_runtime_version metadata: both runtimes must
    // still accept the file and agree bit for bit.
    let Some(python) = support::oracle_python("hand-built graph in LiteRT/TFLM") else {
        return;
    };
    let graph = support::small_graph();
    validate(&graph).unwrap();
    let path =
        std::env::temp_dir().join(format!("nanou-tflite-small-{}.tflite", std::process::id()));
    std::fs::write(&path, write(&graph).unwrap()).unwrap();
    let script = support::oracle_script("compare_models.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&path)
        .args(["--alone", "--inputs", "5", "--seed", "3"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    let _ = std::fs::remove_file(&path);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("\"litert_vs_tflm_differing\": 0"),
        "{stdout}"
    );
    assert!(
        stdout.contains("\"signatures\": [\"serving_default\"]"),
        "{stdout}"
    );
    // A graph that collapsed to a constant output would make the agreement vacuous.
    assert!(!stdout.contains("\"distinct_outputs\": 1}"), "{stdout}");
}
