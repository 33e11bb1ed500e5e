//! The exported INT8 graph against its oracles: LiteRT BUILTIN_REF / TFLM (byte for byte,
//! through the host engine), and the training crate's fake-quantized float forward, which
//! must reproduce the INT8 arithmetic layer by layer (what QAT optimises is what ships).

#[path = "../../nanou-engine/tests/oracle_harness/mod.rs"]
mod oracle_harness;

use burn::module::{Param, RunningState};
use burn::prelude::*;
use burn::tensor::Distribution;
use nanou_data::preprocess::normalize;
use nanou_engine::Model;
use nanou_engine::npy::NpyArray;
use nanou_export::{Calibration, encode, logit_params, read_metadata};
use nanou_kernels::quant::quantize_f32;
use nanou_kernels::quant::QuantParams;
use nanou_train::export::{ExportOp, StudentExport, export_student};
use nanou_train::{INPUT_QPARAMS, NanoU, NanoUConfig, QuantMode, QuantState, RunRecord, seeded_init};
use oracle_harness::{Job, Rng, diff, oracle_python, run_oracle, scratch_dir};

const H: usize = 60;
const W: usize = 80;

/// A random student with non-trivial BN statistics (so folding matters). Drawn under
/// `seeded_init`'s lock, so the two tests here, running at once, get the same model every run.
fn random_student(device: &Device) -> NanoU {
    seeded_init(device, 11, || Ok::<_, ()>(randomise_bn(NanoUConfig::new().init(device), device))).unwrap()
}

fn randomise_bn(mut model: NanoU, device: &Device) -> NanoU {
    for stage in &mut model.stages {
        for block in &mut stage.blocks {
            for layer in [&mut block.depthwise, &mut block.pointwise] {
                let [c] = layer.gamma.val().dims();
                let u = |lo, hi| Tensor::<1>::random([c], Distribution::Uniform(lo, hi), device);
                layer.gamma = Param::from_tensor(u(0.5, 1.5));
                layer.beta = Param::from_tensor(u(-0.3, 0.5));
                layer.running_mean = RunningState::new(u(-0.3, 0.3));
                layer.running_var = RunningState::new(u(0.3, 2.0));
            }
        }
    }
    model
}

/// Smooth random RGB images (blocky noise: the net sees structure, not white noise).
fn images(rng: &mut Rng, n: usize) -> Vec<Vec<u8>> {
    (0..n)
        .map(|_| {
            let cells: Vec<u8> = (0..(H / 6) * (W / 8) * 3).map(|_| rng.range(0, 255) as u8).collect();
            let mut img = vec![0u8; H * W * 3];
            for y in 0..H {
                for x in 0..W {
                    for c in 0..3 {
                        let cell = cells[((y / 6) * (W / 8) + x / 8) * 3 + c] as i64;
                        img[(y * W + x) * 3 + c] = (cell + rng.range(-20, 20)).clamp(0, 255) as u8;
                    }
                }
            }
            img
        })
        .collect()
}

fn nchw(imgs: &[Vec<u8>], device: &Device) -> Tensor<4> {
    let n = imgs.len();
    let mut v = vec![0f32; n * 3 * H * W];
    for (i, img) in imgs.iter().enumerate() {
        let f = normalize(img);
        for p in 0..H * W {
            for c in 0..3 {
                v[i * 3 * H * W + c * H * W + p] = f[p * 3 + c];
            }
        }
    }
    Tensor::from_data(TensorData::new(v, [n, 3, H, W]), device)
}

fn observe(model: &NanoU, rng: &mut Rng, device: &Device) -> QuantState {
    let mut qs = model.new_quant_state(0.1);
    for _ in 0..3 {
        qs.begin(QuantMode::Observe);
        model.forward(nchw(&images(rng, 8), device), &mut qs).expect("observe");
    }
    qs
}

#[test]
fn int8_export_matches_fake_quant_twin_and_litert_and_tflm() {
    let device = Device::flex();
    let model = random_student(&device);
    let mut rng = Rng(5);
    let mut qs = observe(&model, &mut rng, &device);
    let student = export_student(&model, &qs).expect("describe");
    let (graph, bytes) = encode_student(&student);
    assert_eq!(graph.operators.len(), 35);
    let manifest = read_metadata(&nanou_tflite::read(&bytes).expect("re-read")).expect("manifest");
    assert_eq!(manifest.output.domain, nanou_tflite::contract::OutputDomain::Logit);
    let test = images(&mut rng, 8);
    twin_check(&model, &mut qs, &student, &bytes, &test, &device);
    oracle_check("int8_export_matches_fake_quant_twin_and_litert_and_tflm", &bytes, &test);
}

/// Each conv of the fake-quant forward, fed the engine's own int8 input of that layer, gives
/// the engine's int8 output: the same weights, bias, zero points and double rounding.
#[test]
fn every_fake_quant_layer_equals_the_int8_kernel_on_the_same_input() {
    let device = Device::flex();
    let model = random_student(&device);
    let mut rng = Rng(6);
    let qs = observe(&model, &mut rng, &device);
    let student = export_student(&model, &qs).expect("describe");
    let test = images(&mut rng, 2);
    let mut layers: Vec<&nanou_train::quant::qconv_bn::QConvBn> =
        model.stages.iter().flat_map(|s| s.blocks.iter()).flat_map(|b| [&b.depthwise, &b.pointwise]).collect();
    let mut conv = 0;
    for (j, op) in student.ops.iter().enumerate() {
        if !matches!(op, ExportOp::Conv { .. }) {
            continue;
        }
        let (input, qin, [h, w, c]) = engine_prefix(&student, j, &test);
        let (want, qout, [_, _, co]) = engine_prefix(&student, j + 1, &test);
        let mut x = vec![0f32; test.len() * c * h * w];
        for (i, img) in input.iter().enumerate() {
            for (p, &v) in img.iter().enumerate() {
                x[i * c * h * w + (p % c) * h * w + p / c] = (v as i32 - qin.zero_point) as f32 * qin.scale;
            }
        }
        let x = Tensor::<4>::from_data(TensorData::new(x, [test.len(), c, h, w]), &device);
        let mut one = QuantState::new(1, qs.momentum, QuantMode::Frozen);
        one.observers[0] = qs.observers[conv];
        one.begin(QuantMode::Frozen);
        let y = match layers.get_mut(conv) {
            Some(layer) => layer.forward(x, Some(qin), &mut one),
            None => model.head.forward(x, Some(qin), &mut one),
        };
        let y = y.expect("frozen layer").0.into_data().try_to_vec::<f32>().unwrap();
        let mut equal = 0;
        for (i, img) in want.iter().enumerate() {
            for (p, &v) in img.iter().enumerate() {
                equal += (quantize_f32(y[i * co * h * w + (p % co) * h * w + p / co], qout) == v) as usize;
            }
        }
        let n = want.len() * want[0].len();
        // f32 accumulation in the float conv may, very rarely, land across a rounding boundary
        // (1 in 9,600 seen); a single rounding instead of the kernel's double rounding is off
        // on 0.06–1.2 % of every layer's values.
        assert!(equal * 5_000 >= n * 4_999, "conv {conv} (op {j}): {equal} of {n} equal");
        conv += 1;
    }
    assert_eq!(conv, 29);
}

fn encode_student(student: &StudentExport) -> (nanou_tflite::Graph, Vec<u8>) {
    let run = RunRecord::new(serde_json::json!({"test": true}), 0, String::new(), String::new());
    encode(student, &run, "random", false, &Calibration::QatObservers).expect("encode")
}

fn quantize_input(img: &[u8]) -> Vec<i8> {
    normalize(img).iter().map(|&v| quantize_f32(v, INPUT_QPARAMS)).collect()
}

/// The host engine's int8 output (NHWC) of the first `ops` ops of `student` on each image,
/// with its quantization and `[h, w, c]`; `ops = 0` is the quantized input itself.
fn engine_prefix(student: &StudentExport, ops: usize, imgs: &[Vec<u8>]) -> (Vec<Vec<i8>>, QuantParams, [usize; 3]) {
    let inputs: Vec<Vec<i8>> = imgs.iter().map(|img| quantize_input(img)).collect();
    if ops == 0 {
        return (inputs, INPUT_QPARAMS, [H, W, 3]);
    }
    let mut prefix = student.clone();
    prefix.ops.truncate(ops);
    let (graph, bytes) = encode_student(&prefix);
    let out = &graph.tensors[graph.outputs[0]];
    let q = out.quant.as_ref().expect("int8 output");
    let q = QuantParams { scale: q.scale[0], zero_point: q.zero_point[0] as i32 };
    let hwc = [out.shape[1], out.shape[2], out.shape[3]];
    let mut engine = Model::from_bytes(&bytes).expect("engine loads the prefix");
    let outputs = inputs
        .iter()
        .map(|x| {
            let mut y = vec![0i8; hwc.iter().product()];
            engine.run(x, &mut y).expect("run");
            y
        })
        .collect();
    (outputs, q, hwc)
}

/// The whole fake-quant forward against the engine: per-layer equality (previous test) keeps
/// the end-to-end logits equal too, up to rare f32 boundary cases that propagate.
fn twin_check(model: &NanoU, qs: &mut QuantState, student: &StudentExport, bytes: &[u8], test: &[Vec<u8>], device: &Device) {
    qs.begin(QuantMode::Frozen);
    let twin = model.forward(nchw(test, device), qs).expect("frozen forward");
    let out_q = logit_params(student).unwrap();
    let twin: Vec<i8> = twin.into_data().try_to_vec::<f32>().unwrap().iter().map(|&v| quantize_f32(v, out_q)).collect();
    let mut engine = Model::from_bytes(bytes).expect("engine loads the export");
    let mut ours = Vec::new();
    for img in test {
        let mut y = vec![0i8; H * W];
        engine.run(&quantize_input(img), &mut y).expect("run");
        ours.extend(y);
    }
    let equal = ours.iter().zip(&twin).filter(|(a, b)| a == b).count();
    let within = ours.iter().zip(&twin).filter(|(a, b)| (**a as i32 - **b as i32).abs() <= 1).count();
    let n = ours.len();
    assert!(equal * 100 >= n * 99, "only {equal} of {n} logits equal the fake-quant twin");
    assert!(within * 1000 >= n * 999, "only {within} of {n} logits within 1 LSB of the fake-quant twin");
}

fn oracle_check(test_name: &str, bytes: &[u8], test: &[Vec<u8>]) {
    let Some(py) = oracle_python(test_name) else { return };
    let mut engine = Model::from_bytes(bytes).expect("engine loads the export");
    let mut inputs = Vec::new();
    let mut ours = Vec::new();
    for img in test {
        let x = quantize_input(img);
        let mut y = vec![0i8; H * W];
        engine.run(&x, &mut y).expect("run");
        inputs.extend(x);
        ours.extend(y.iter().map(|&v| v as u8));
    }
    let dir = scratch_dir("export-twin");
    let model_path = dir.join("student.tflite");
    std::fs::write(&model_path, bytes).unwrap();
    let input_path = dir.join("x.npy");
    NpyArray::from_i8(vec![test.len(), H, W, 3], &inputs).write(&input_path).unwrap();
    let out = run_oracle(&py, &dir, &[Job { model: model_path, input: input_path, tflm: true }]);
    for (name, res) in [("LiteRT BUILTIN_REF", Some(&out[0].litert)), ("TFLM", out[0].tflm.as_ref())] {
        let y = res.expect("asked").as_ref().unwrap_or_else(|e| panic!("{name} failed on the export: {e}"));
        let theirs: Vec<u8> = y.as_i8().expect("int8 output").iter().map(|&v| v as u8).collect();
        let (n, m) = diff(&ours, &theirs);
        assert_eq!(n, 0, "{name}: {n} of {} bytes differ (max {m} LSB)", ours.len());
    }
}
