//! Differential tests: every kernel against LiteRT `BUILTIN_REF` and TFLM on one-op models,
//! and every op of the two reference Nano-U models (real weights) against LiteRT.
//!
//! `tests/oracle/single_op.py` builds small int8 models (odd sizes, SAME/VALID, strides,
//! dilation, depth multipliers, broadcasting, all resize modes) and records both reference
//! interpreters' outputs; this test replays the cases through nanou-kernels. The oracle is
//! the venv interpreter (`NANOU_ORACLE_PYTHON`, else `<workspace>/.venv/bin/python`);
//! set `NANOU_SKIP_ORACLE=1` to skip when it is not installed.

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use nanou_kernels::add::{AddParams, add};
use nanou_kernels::concat::{ConcatInput, ConcatParams, concatenation};
use nanou_kernels::conv::{ConvParams, conv_2d};
use nanou_kernels::depthwise_conv::{DepthwiseParams, depthwise_conv_2d};
use nanou_kernels::dequantize::dequantize;
use nanou_kernels::fully_connected::{FullyConnectedParams, fully_connected};
use nanou_kernels::logistic::{LogisticParams, LogisticTable, logistic, logistic_table};
use nanou_kernels::pad::{PadParams, pad};
use nanou_kernels::pool::{PoolParams, average_pool_2d, max_pool_2d};
use nanou_kernels::quant::{FixedMultiplier, FusedActivation, QuantParams};
use nanou_kernels::quantize::{RequantizeParams, quantize, requantize};
use nanou_kernels::resize_nearest::{ResizeNearestParams, resize_nearest};
use nanou_kernels::softmax::{SoftmaxParams, softmax};
use nanou_kernels::{Padding, Shape4, WindowSpec};
use nanou_testkit::{model_path, oracle_python};
use serde_json::Value;

/// The one-op oracle cases, generated once per test binary (the tests run in parallel).
fn cases() -> Option<&'static [Value]> {
    static CASES: OnceLock<Option<Vec<Value>>> = OnceLock::new();
    CASES.get_or_init(|| generate_cases("single_op.py", &[])).as_deref()
}

/// Runs `tests/oracle/<script> OUT.json <args>` with the oracle interpreter.
fn generate_cases(script: &str, args: &[PathBuf]) -> Option<Vec<Value>> {
    let python = oracle_python(&format!("the {script} oracle cases"))?;
    let out = std::env::temp_dir().join(format!("nanou-kernel-{script}-{}.json", std::process::id()));
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/oracle").join(script);
    let status = Command::new(&python).arg(&script).arg(&out).args(args).status().expect("failed to start the oracle interpreter");
    assert!(status.success(), "{} failed: {status}", script.display());
    let text = std::fs::read_to_string(&out).expect("oracle wrote no cases");
    let _ = std::fs::remove_file(&out);
    Some(serde_json::from_str::<Value>(&text).expect("oracle cases are not JSON").as_array().cloned().unwrap_or_default())
}

fn ints<T: TryFrom<i64>>(v: &Value) -> Vec<T> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| T::try_from(x.as_i64().expect("integer")).ok().expect("in range"))
        .collect()
}

fn shape(v: &Value) -> Shape4 {
    let d: Vec<usize> = ints(v);
    // Pad lower ranks with leading 1s, as TFLite's ExtendedShape does.
    let mut dims = [1; 4];
    dims[4 - d.len()..].copy_from_slice(&d);
    Shape4::from_dims(dims)
}

fn pair(v: &Value) -> (usize, usize) {
    let d: Vec<usize> = ints(v);
    (d[0], d[1])
}

fn quant(v: &Value) -> QuantParams {
    QuantParams { scale: v[0].as_f64().expect("scale") as f32, zero_point: v[1].as_i64().expect("zero point") as i32 }
}

fn act(v: &Value) -> FusedActivation {
    match v.as_str().expect("activation") {
        "none" => FusedActivation::None,
        "relu" => FusedActivation::Relu,
        "relu6" => FusedActivation::Relu6,
        "relu_n1_to_1" => FusedActivation::ReluN1To1,
        other => panic!("unknown activation {other}"),
    }
}

fn floats(v: &Value) -> Vec<f32> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("float") as f32).collect()
}

fn window(c: &Value) -> WindowSpec {
    let (kh, kw) = pair(&c["kernel"]);
    let (sh, sw) = pair(&c["stride"]);
    let padding = if c["padding"] == "same" { Padding::Same } else { Padding::Valid };
    let spec = WindowSpec::new(padding, kh, kw, sh, sw);
    if c.get("dilation").is_some() {
        let (dh, dw) = pair(&c["dilation"]);
        spec.with_dilation(dh, dw)
    } else {
        spec
    }
}

/// Runs one int8-output case on every SIMD build of the fast paths the CPU has (portable,
/// AVX2, AVX-512); all must agree, and the result is returned.
fn run_case(c: &Value) -> Vec<i8> {
    // The build switch is process-global: keep the runs of a case together.
    static SWITCH: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    nanou_kernels::set_simd_level(nanou_kernels::SimdLevel::Portable).unwrap();
    let portable = run_case_once(c);
    for level in nanou_kernels::simd_levels().skip(1) {
        nanou_kernels::set_simd_level(level).unwrap();
        assert_eq!(portable, run_case_once(c), "portable and {} fast paths disagree on {c}", level.name());
    }
    portable
}

fn run_case_once(c: &Value) -> Vec<i8> {
    let kind = c["kind"].as_str().expect("kind");
    let input: Vec<i8> = if kind == "quantize" { Vec::new() } else { ints(&c["inputs"][0]) };
    let mut out = vec![0_i8; c["litert"].as_array().expect("litert").len()];
    match kind {
        "conv" | "depthwise" => {
            let in_shape = shape(&c["in_shape"]);
            let out_shape = shape(&c["out_shape"]);
            let w_shape = shape(&c["w_shape"]);
            let weights: Vec<i8> = ints(&c["weights"]);
            let bias: Vec<i32> = ints(&c["bias"]);
            let scales = floats(&c["w_scales"]);
            let mut storage = vec![FixedMultiplier::default(); out_shape.c];
            if kind == "conv" {
                let p = ConvParams::new(window(c), in_shape, quant(&c["in_q"]), &scales, quant(&c["out_q"]), act(&c["act"]), &mut storage).unwrap();
                conv_2d(&p, in_shape, &input, w_shape, &weights, Some(&bias), out_shape, &mut out).unwrap();
            } else {
                let mult = c["mult"].as_u64().unwrap() as usize;
                let p = DepthwiseParams::new(window(c), mult, in_shape, quant(&c["in_q"]), &scales, quant(&c["out_q"]), act(&c["act"]), &mut storage).unwrap();
                depthwise_conv_2d(&p, in_shape, &input, w_shape, &weights, Some(&bias), out_shape, &mut out).unwrap();
            }
        }
        "max_pool" | "avg_pool" => {
            let (in_shape, out_shape) = (shape(&c["in_shape"]), shape(&c["out_shape"]));
            let p = PoolParams::new("POOL", window(c), in_shape, quant(&c["out_q"]), act(&c["act"])).unwrap();
            if kind == "max_pool" {
                max_pool_2d(&p, in_shape, &input, out_shape, &mut out).unwrap();
            } else {
                average_pool_2d(&p, in_shape, &input, out_shape, &mut out).unwrap();
            }
        }
        "resize" => {
            let p = ResizeNearestParams {
                align_corners: c["align_corners"].as_bool().unwrap(),
                half_pixel_centers: c["half_pixel_centers"].as_bool().unwrap(),
            };
            resize_nearest(p, shape(&c["in_shape"]), &input, shape(&c["out_shape"]), &mut out).unwrap();
        }
        "logistic" => {
            let out_q = QuantParams { scale: 1.0 / 256.0, zero_point: -128 };
            let p = LogisticParams::new(quant(&c["in_q"]), out_q).unwrap();
            logistic(&p, &input, &mut out).unwrap();
        }
        "softmax" => {
            let out_q = QuantParams { scale: 1.0 / 256.0, zero_point: -128 };
            let p = SoftmaxParams::new(c["beta"].as_f64().unwrap() as f32, quant(&c["in_q"]), out_q).unwrap();
            softmax(&p, c["depth"].as_u64().unwrap() as usize, &input, &mut out).unwrap();
        }
        "add" => {
            let p = AddParams::new(quant(&c["in_q"]), quant(&c["in2_q"]), quant(&c["out_q"]), act(&c["act"])).unwrap();
            let input2: Vec<i8> = ints(&c["inputs"][1]);
            add(&p, shape(&c["in_shape"]), &input, shape(&c["in2_shape"]), &input2, shape(&c["out_shape"]), &mut out).unwrap();
        }
        "fc" => {
            let scales = floats(&c["w_scales"]);
            let mut storage = vec![FixedMultiplier::default(); scales.len()];
            let p = FullyConnectedParams::new(quant(&c["in_q"]), &scales, 0, quant(&c["out_q"]), act(&c["act"]), &mut storage).unwrap();
            let weights: Vec<i8> = ints(&c["weights"]);
            let bias: Vec<i32> = ints(&c["bias"]);
            fully_connected(&p, c["depth"].as_u64().unwrap() as usize, &input, &weights, Some(&bias), &mut out).unwrap();
        }
        "concat" => {
            let q = quant(&c["in_q"]);
            let input2: Vec<i8> = ints(&c["inputs"][1]);
            let inputs = [
                ConcatInput { shape: shape(&c["in_shape"]), data: &input, quant: q },
                ConcatInput { shape: shape(&c["in2_shape"]), data: &input2, quant: q },
            ];
            concatenation(&ConcatParams { axis: 3, output: q }, &inputs, shape(&c["out_shape"]), &mut out).unwrap();
        }
        "pad" => {
            let before: Vec<usize> = ints(&c["before"]);
            let after: Vec<usize> = ints(&c["after"]);
            let p = PadParams::new(before.try_into().unwrap(), after.try_into().unwrap(), quant(&c["in_q"]).zero_point, None);
            pad(&p, shape(&c["in_shape"]), &input, shape(&c["out_shape"]), &mut out).unwrap();
        }
        "quantize" => quantize(quant(&c["out_q"]), &floats(&c["inputs"][0]), &mut out).unwrap(),
        "requantize" => requantize(&RequantizeParams::new(quant(&c["in_q"]), quant(&c["out_q"])), &input, &mut out).unwrap(),
        other => panic!("unknown case kind {other}"),
    }
    out
}

#[test]
fn kernels_match_litert_reference_and_tflm_bit_exactly() {
    let Some(cases) = cases() else { return };
    assert!(cases.len() > 40, "too few oracle cases: {}", cases.len());
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let kind = c["kind"].as_str().unwrap();
        if kind == "dequantize" {
            let input: Vec<i8> = ints(&c["inputs"][0]);
            let mut out = vec![0.0_f32; input.len()];
            dequantize(quant(&c["in_q"]), &input, &mut out).unwrap();
            for oracle in ["litert", "tflm"] {
                if out != floats(&c[oracle]) {
                    failures.push(format!("case {i} dequantize differs from {oracle}"));
                }
            }
            continue;
        }
        let got = run_case(c);
        for oracle in ["litert", "tflm"] {
            let want: Vec<i8> = ints(&c[oracle]);
            // FULLY_CONNECTED rounds once in LiteRT 2.3 (the kernel follows it) and twice in
            // TFLM: TFLM may be 1 LSB off near ties, never more.
            let tolerance = if kind == "fc" && oracle == "tflm" { 1 } else { 0 };
            let diffs = got.iter().zip(&want).filter(|(a, b)| (**a as i32 - **b as i32).abs() > tolerance).count();
            if diffs > 0 || got.len() != want.len() {
                let max = got.iter().zip(&want).map(|(&a, &b)| (a as i32 - b as i32).abs()).max().unwrap_or(0);
                failures.push(format!("case {i} {kind}: {diffs}/{} elements differ from {oracle} (max {max} LSB)", want.len()));
            }
        }
    }
    assert!(failures.is_empty(), "{} mismatches:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn logistic_table_matches_litert_too() {
    let Some(cases) = cases() else { return };
    let out_q = QuantParams { scale: 1.0 / 256.0, zero_point: -128 };
    let mut checked = 0;
    for c in cases.iter().filter(|c| c["kind"] == "logistic") {
        let input: Vec<i8> = ints(&c["inputs"][0]);
        let table = LogisticTable::new(quant(&c["in_q"]), out_q).unwrap();
        let mut out = vec![0_i8; input.len()];
        logistic_table(&table, &input, &mut out).unwrap();
        let want: Vec<i8> = ints(&c["litert"]);
        let diffs: Vec<_> = out.iter().zip(&want).zip(&input).filter(|((a, b), _)| a != b).map(|((a, b), x)| (*x, *a, *b)).collect();
        assert!(diffs.is_empty(), "in_q {:?}: (input, table, litert) {diffs:?}", c["in_q"]);
        checked += 1;
    }
    assert!(checked >= 3);
}

#[test]
fn kernels_match_litert_on_every_op_of_the_reference_models() {
    let models = ["TinyAgri", "BotanicGarden"].map(model_path);
    let Some(cases) = generate_cases("model_ops.py", &models) else { return };
    // 35 ops per model (SPEC §5).
    assert_eq!(cases.len(), 70, "unexpected op count in the reference models");
    let mut failures = Vec::new();
    for c in &cases {
        let got = run_case(c);
        let want: Vec<i8> = ints(&c["litert"]);
        let diffs = got.iter().zip(&want).filter(|(a, b)| a != b).count();
        if diffs > 0 || got.len() != want.len() {
            failures.push(format!("{} op {} ({}): {diffs}/{} elements differ", c["model"], c["op_index"], c["kind"], want.len()));
        }
    }
    assert!(failures.is_empty(), "{} ops differ from LiteRT:\n{}", failures.len(), failures.join("\n"));
}
