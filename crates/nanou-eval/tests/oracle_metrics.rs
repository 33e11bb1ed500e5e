//! Cross-check against an independent numpy oracle on the reference INT8 models: LiteRT
//! (`BUILTIN_REF`) produces int8 outputs; numpy scores the dequantized probabilities; nanou-eval
//! scores the int8 values in the quantized domain. Counts must match exactly, scores to 1e-12.

use std::path::Path;
use std::process::Command;

use nanou_eval::{Evaluator, Metrics, OutputDomain};
use nanou_kernels::quant::QuantParams;
use nanou_testkit::{model_path, oracle_python};
use serde_json::Value;

fn run_oracle(python: &Path, model: &str) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/oracle/metrics_oracle.py");
    let model = model_path(model);
    let out = Command::new(python)
        .arg(&script)
        .arg(&model)
        .args(["11", "6"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "oracle failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("oracle prints JSON")
}

fn counts(v: &Value) -> [u64; 4] {
    let a: Vec<u64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    [a[0], a[1], a[2], a[3]]
}

fn assert_metrics(what: &str, ours: &Metrics, oracle: &Value, tol: f64) {
    for (key, v) in [
        ("miou", ours.miou),
        ("iou_fg", ours.iou_fg),
        ("iou_bg", ours.iou_bg),
        ("precision", ours.precision),
        ("recall", ours.recall),
        ("f1", ours.f1),
        ("f05", ours.f05),
        ("f2", ours.f2),
    ] {
        let expected = oracle[key].as_f64().unwrap();
        assert!(
            (v - expected).abs() <= tol,
            "{what} {key}: ours {v}, oracle {expected}"
        );
    }
}

fn int8_scores_match_numpy(model: &str) {
    let Some(python) = oracle_python(&format!("the numpy/LiteRT metrics check on {model}")) else {
        return;
    };
    let o = run_oracle(&python, model);
    let params = QuantParams {
        scale: o["scale"].as_f64().unwrap() as f32,
        zero_point: o["zero_point"].as_i64().unwrap() as i32,
    };
    let mut eval = Evaluator::new(0.5).unwrap();
    for img in o["images"].as_array().unwrap() {
        let q: Vec<i8> = img["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_i64().unwrap() as i8)
            .collect();
        let gt: Vec<u8> = img["gt"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as u8)
            .collect();
        eval.add_int8(
            img["sequence"].as_str().unwrap(),
            &q,
            &gt,
            params,
            OutputDomain::Logit,
        )
        .unwrap();
    }
    let s = eval.summary();
    let c = s.confusion;
    assert_eq!(
        [c.tp, c.fp, c.fn_, c.tn],
        counts(&o["confusion"]),
        "{model}: confusion at 0.5"
    );
    assert!(
        c.tp > 0 && c.fp > 0 && c.fn_ > 0 && c.tn > 0,
        "fixture must populate every cell: {c:?}"
    );
    assert_metrics(model, &s.metrics, &o["metrics"], 1e-12);
    for (row, expected) in s.sweep.iter().zip(o["sweep"].as_array().unwrap()) {
        let c = row.confusion;
        assert_eq!(
            [c.tp, c.fp, c.fn_, c.tn],
            counts(expected),
            "{model}: sweep at {}",
            row.threshold
        );
    }
    let iw = s.image_wise;
    assert!((iw.miou.unwrap() - o["imagewise_miou"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(iw.empty_gt_images, o["empty_gt_images"].as_u64().unwrap());
    assert_eq!(s.per_sequence.sequences.len(), 3);
    assert_metrics("sequence mean", &s.per_sequence.mean, &o["seq_mean"], 1e-12);
    assert_metrics("sequence std", &s.per_sequence.std, &o["seq_std"], 1e-12);
}

#[test]
fn int8_scores_match_numpy_on_tinyagri() {
    int8_scores_match_numpy("TinyAgri");
}

#[test]
fn int8_scores_match_numpy_on_botanic_garden() {
    int8_scores_match_numpy("BotanicGarden");
}
