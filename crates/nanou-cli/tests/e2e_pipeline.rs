//! End-to-end smoke test of the `nanou` binary: a tiny synthetic set, one epoch per phase,
//! export, eval against LiteRT, predict, resume, and the errors users meet first.

use std::path::Path;
use std::process::{Command, Output};

fn nanou(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nanou")).args(args).output().expect("start nanou")
}

/// Runs a command that must succeed; returns (stdout, stdout + stderr).
fn ok_split(args: &[&str]) -> (String, String) {
    let out = nanou(args);
    let (so, se) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "nanou {args:?} failed\nstdout:\n{so}\nstderr:\n{se}");
    (so.to_string(), format!("{so}{se}"))
}

fn ok(args: &[&str]) -> String {
    ok_split(args).1
}

fn fails(args: &[&str]) -> String {
    let out = nanou(args);
    assert!(!out.status.success(), "nanou {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Whether the LiteRT checks run (see `nanou_testkit::oracle_python`: missing fails unless
/// `NANOU_SKIP_ORACLE=1`).
fn oracle_present() -> bool {
    nanou_testkit::oracle_python("the LiteRT checks").is_some()
}

#[test]
fn tiny_pipeline_exports_evaluates_predicts_and_resumes() {
    let oracle = oracle_present();
    let out = std::env::temp_dir().join(format!("nanou-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    let mut args = vec!["pipeline", "--preset", "smoke", "--out", o];
    if !oracle {
        args.push("--no-oracle");
    }
    let log = ok(&args);
    for f in ["model.tflite", "eval.json", "report/report.html", "report/report.md", "deploy/nano_u_int8.tflite"] {
        assert!(out.join(f).is_file(), "{f} missing after the pipeline\n{log}");
    }
    let eval: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("eval.json")).unwrap()).unwrap();
    // Teacher FP32, student QAT-float, INT8 host engine, INT8 compiled engine (macro path).
    assert_eq!(eval.as_object().unwrap().len(), 4, "{eval}");
    let (host, compiled) = (&eval["student INT8 host engine"]["summary"], &eval["student INT8 compiled engine"]["summary"]);
    assert_eq!(host["confusion"], compiled["confusion"], "compiled engine scores differ from the host engine's");
    assert!(log.contains("compiled engine: byte-identical to the host engine"), "{log}");
    if oracle {
        let a = &eval["student INT8 host engine"]["litert"];
        assert_eq!(a["equal"], a["total"], "engine differs from LiteRT on the test split: {a}");
        assert!(log.contains("byte-identical on the whole test split"), "{log}");
    }

    // The compiled engine's scratch folder lives in the run folder and goes with the run; one
    // left by a killed run (a temporary no process holds) goes with the next start.
    let scratch = |out: &Path| -> Vec<String> {
        let names = std::fs::read_dir(out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned());
        names.filter(|n| n.contains("compiled-engine-io")).collect()
    };
    assert_eq!(scratch(&out), Vec::<String>::new());
    let killed = out.join(".compiled-engine-io.tmp-999999-0");
    std::fs::create_dir(&killed).unwrap();
    std::fs::write(killed.join("x.npy"), b"left by a killed run").unwrap();

    // Resumable: every stage is found complete and skipped.
    let again = ok(&args);
    assert_eq!(scratch(&out), Vec::<String>::new(), "{again}");
    for stage in ["data", "teacher", "student", "export"] {
        assert!(again.lines().any(|l| l.contains(&format!("{stage}:")) && l.contains("skipped")), "{stage} not skipped:\n{again}");
    }

    // A model.tflite that is not the student's export (here a published model) is replaced by
    // it on resume, so the deploy copy is the run's own model.
    let exported = std::fs::read(out.join("model.tflite")).unwrap();
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/models/TinyAgri.tflite"), out.join("model.tflite")).unwrap();
    let again = ok(&[&args[..], &["--no-compiled"][..]].concat());
    assert!(again.contains("is not the export of") && again.contains("replaced by it"), "{again}");
    assert_eq!(std::fs::read(out.join("model.tflite")).unwrap(), exported);
    assert_eq!(std::fs::read(out.join("deploy/nano_u_int8.tflite")).unwrap(), exported);

    // Another seed is another run: refused, naming both settings, instead of "done" by skipping.
    let e = fails(&[&args[..], &["--seed", "5"][..]].concat());
    assert!(e.contains("other settings") && e.contains("\"seed\":5"), "{e}");
    // --no-compiled scores without building the compile-time engine (the same run otherwise).
    let log = ok(&[&args[..], &["--no-compiled"][..]].concat());
    assert!(log.contains("compiled engine: not run: --no-compiled"), "{log}");

    let data = out.join("data");
    let model = out.join("model.tflite");
    let (d, m) = (data.to_str().unwrap(), model.to_str().unwrap());
    let mut eval_args = vec!["eval", "--model", m, "--data", d, "--split", "test", "--json"];
    if !oracle {
        eval_args.push("--no-oracle");
    }
    let json: serde_json::Value = serde_json::from_str(&ok_split(&eval_args).0)
        .unwrap_or_else(|e| panic!("eval --json is not JSON: {e}"));
    assert!(json["summary"]["metrics"]["miou"].as_f64().is_some(), "{json}");
    let ckpt = out.join("student/best.ckpt");
    let line = ok(&["eval", "--model", ckpt.to_str().unwrap(), "--data", d, "--split", "val"]);
    assert!(line.contains("student QAT-float on val"), "{line}");

    // Re-export from the checkpoint, with PTQ on the val split and a LOGISTIC output.
    let ptq = out.join("ptq.tflite");
    let line = ok(&["export", "--checkpoint", ckpt.to_str().unwrap(), "--out", ptq.to_str().unwrap(), "--data", d, "--recalibrate", "--sigmoid"]);
    assert!(line.contains("36 ops") && line.contains("PTQ"), "{line}");

    let img = std::fs::read_dir(data.join("test/img")).unwrap().next().unwrap().unwrap().path();
    let pred = out.join("pred");
    ok(&["predict", m, img.to_str().unwrap(), "--out", pred.to_str().unwrap()]);
    let stem = img.file_stem().unwrap().to_str().unwrap();
    for f in [format!("{stem}.mask.png"), format!("{stem}.overlay.png")] {
        assert!(pred.join(&f).is_file(), "{f} missing");
    }

    // Errors name what is wrong.
    let teacher = out.join("teacher/best.ckpt");
    assert!(fails(&["export", "--checkpoint", teacher.to_str().unwrap(), "--out", "/dev/null"]).contains("teacher"));
    assert!(fails(&["export", "--checkpoint", m, "--out", "/dev/null"]).contains("not a nanou checkpoint"));
    assert!(fails(&["predict", ckpt.to_str().unwrap(), img.to_str().unwrap(), "--out", o]).contains("nanou export"));
    assert!(fails(&["eval", "--model", m, "--data", d, "--split", "holdout"]).contains("unknown split"));
    let empty = out.join("empty");
    std::fs::create_dir_all(empty.join("test/img")).unwrap();
    std::fs::create_dir_all(empty.join("test/mask")).unwrap();
    let e = fails(&["eval", "--model", m, "--data", empty.to_str().unwrap()]);
    assert!(e.contains("test"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A finished phase is reused only on the data it was trained on: a `--data` refilled since
/// is refused, not reported done with the old models.
#[test]
fn a_rerun_on_refilled_data_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (data, out) = (tmp.path().join("data"), tmp.path().join("run"));
    let (d, o) = (data.to_str().unwrap(), out.to_str().unwrap());
    let synth = |seed: &str| ok(&["synth", "--out", d, "--sequences", "6", "--frames", "3", "--seed", seed]);
    synth("1");
    let args = ["pipeline", "--preset", "smoke", "--data", d, "--out", o, "--no-oracle", "--no-compiled"];
    ok(&args);
    std::fs::rename(&data, tmp.path().join("data.old")).unwrap();
    synth("2");
    let before = std::fs::read(out.join("eval.json")).unwrap();
    let e = fails(&args);
    assert!(e.contains("trained on other data") && e.contains(&out.join("teacher").display().to_string()), "{e}");
    assert_eq!(std::fs::read(out.join("eval.json")).unwrap(), before, "the refused rerun rewrote the scores");
}

/// A one-op CONV_2D model `[1, h, w, 3] → [1, h, w, c_out]`.
fn one_conv_model(h: usize, w: usize, c_out: usize) -> Vec<u8> {
    use nanou_tflite::{Activation, Conv2DOptions, DType, Graph, OpKind, Operator, Padding, Quantization, Tensor};
    let t = |name: &str, shape: Vec<usize>, dtype, quant, data| Tensor { name: name.into(), shape, dtype, quant, data };
    let per_channel = |s: f32| Quantization { scale: vec![s; c_out], zero_point: vec![0; c_out], axis: 0 };
    let g = Graph {
        tensors: vec![
            t("x", vec![1, h, w, 3], DType::Int8, Some(Quantization::per_tensor(1.0 / 127.5, 0)), None),
            t("w", vec![c_out, 1, 1, 3], DType::Int8, Some(per_channel(0.01)), Some(vec![1; 3 * c_out])),
            t("b", vec![c_out], DType::Int32, Some(per_channel(0.01 / 127.5)), Some(vec![0; 4 * c_out])),
            t("y", vec![1, h, w, c_out], DType::Int8, Some(Quantization::per_tensor(0.05, 0)), None),
        ],
        operators: vec![Operator {
            kind: OpKind::Conv2D(Conv2DOptions { padding: Padding::Same, stride_h: 1, stride_w: 1, dilation_h: 1, dilation_w: 1, activation: Activation::None }),
            inputs: vec![Some(0), Some(1), Some(2)],
            outputs: vec![3],
        }],
        inputs: vec![0],
        outputs: vec![3],
        ..Graph::default()
    };
    nanou_tflite::write(&g).unwrap()
}

#[test]
fn eval_rejects_models_that_do_not_fit_the_data() {
    let dir = std::env::temp_dir().join(format!("nanou-e2e-wrong-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Any dataset will do: the model is rejected before a pixel is scored.
    let data = dir.join("data");
    let cfg = nanou_data::synth::SynthConfig { sequences: 10, frames: 2, ..Default::default() };
    nanou_data::synth::generate(&data, &cfg, &|| {}).unwrap();
    // A 2-channel output: the wrong model type for segmentation data; a 120×160 input: the
    // wrong resolution for 60×80 data.
    for (name, bytes, expect) in [
        ("two_channel.tflite", one_conv_model(60, 80, 2), "wrong model type"),
        ("hi_res.tflite", one_conv_model(120, 160, 1), "does not match the data"),
    ] {
        let model = dir.join(name);
        std::fs::write(&model, bytes).unwrap();
        let e = fails(&["eval", "--model", model.to_str().unwrap(), "--data", data.to_str().unwrap(), "--no-oracle"]);
        assert!(e.contains(expect) && e.contains(name), "{name}: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
