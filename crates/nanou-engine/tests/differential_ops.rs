//! Differential op coverage: ≥500 seeded random one-op and small multi-op models, written with
//! `nanou_tflite::write`, run by the engine and by LiteRT BUILTIN_REF (and TFLM) in ONE Python
//! process; every output byte must match, on every SIMD build of the kernels the CPU has.

mod model_gen;
mod oracle_harness;

use model_gen::{Act, Builder};
use nanou_engine::Model;
use nanou_engine::npy::{NpyArray, NpyDType};
use nanou_tflite::{DType, OpKind, Quantization, Tensor};
use oracle_harness::{Job, Rng, diff, on_every_simd_level, oracle_python, run_oracle, scratch_dir};

const CASES: u64 = 612;
const BATCH: usize = 3;

/// Case kinds, cycled so each gets ≥ CASES / KINDS seeds.
const KINDS: u64 = 17;

fn build(kind: u64, rng: &mut Rng) -> (nanou_tflite::Graph, String) {
    let mut b = Builder::new();
    let x = model_gen::input(&mut b, rng, 12, 8);
    let y = match kind {
        0 => model_gen::conv(&mut b, rng, &x),
        1 => model_gen::depthwise(&mut b, rng, &x, None),
        2 => model_gen::pool(&mut b, rng, &x, true),
        3 => model_gen::pool(&mut b, rng, &x, false),
        4 => model_gen::resize(&mut b, rng, &x),
        5 => {
            let q = model_gen::rand_q(rng);
            let d = model_gen::depthwise(&mut b, rng, &x, Some(q));
            if rng.range(0, 1) == 0 {
                model_gen::add(&mut b, rng, &x, &d)
            } else {
                model_gen::add(&mut b, rng, &d, &x)
            }
        }
        6 => add_broadcast(&mut b, rng, &x),
        7 => concat_dag(&mut b, rng, &x),
        8 => model_gen::pad(&mut b, rng, &x),
        9 => model_gen::requantize(&mut b, rng, &x),
        10 => {
            let f = model_gen::flatten(&mut b, &x);
            model_gen::fully_connected(&mut b, rng, &f)
        }
        11 => return quantize_from_float(b, rng, x),
        12 => return dequantize_to_float(b, rng, x),
        13 => chain(&mut b, rng, &x),
        15 => model_gen::logistic(&mut b, &x),
        16 => model_gen::softmax(&mut b, rng, &x),
        _ => {
            // Fan-out + two skips: y = add(conv(x'), x') with x' = resize(x), then pool.
            let r = model_gen::resize(&mut b, rng, &x);
            let q = model_gen::rand_q(rng);
            let d = model_gen::depthwise(&mut b, rng, &r, Some(q));
            let s = model_gen::add(&mut b, rng, &d, &r);
            let c = model_gen::concat(&mut b, &[&r, &r], 3);
            let _ = c; // an unused branch: the planner must still place it
            model_gen::pool(&mut b, rng, &s, true)
        }
    };
    b.finish(x.t, y.t)
}

/// ADD of x with a broadcast operand from a global/row pooling of x.
fn add_broadcast(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let [_, h, w, c] = x.shape[..] else {
        unreachable!()
    };
    let (fh, fw) = if rng.range(0, 1) == 0 { (h, w) } else { (1, w) };
    let o = nanou_tflite::Pool2DOptions {
        padding: nanou_tflite::Padding::Valid,
        stride_h: 1,
        stride_w: 1,
        filter_h: fh,
        filter_w: fw,
        activation: nanou_tflite::Activation::None,
    };
    let p = b.act(&[1, h - fh + 1, 1, c], x.q);
    b.desc
        .push(format!("MAX_POOL {fh}x{fw} (broadcast operand)"));
    b.op(OpKind::MaxPool2D(o), vec![Some(x.t)], vec![p.t]);
    if rng.range(0, 1) == 0 {
        model_gen::add(b, rng, x, &p)
    } else {
        model_gen::add(b, rng, &p, x)
    }
}

/// CONCATENATION of x with branches derived from it (same quantization), on H, W or C.
fn concat_dag(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    match rng.range(0, 2) {
        0 => {
            let d = model_gen::depthwise(b, rng, x, Some(x.q));
            model_gen::concat(b, &[x, &d, x], 3)
        }
        1 => {
            let r = model_gen::resize(b, rng, x);
            // Concatenate along the axis the resize left alone when possible.
            let axis = if r.shape[2] == x.shape[2] {
                1
            } else if r.shape[1] == x.shape[1] {
                2
            } else {
                0
            };
            if axis == 0 {
                model_gen::concat(b, &[&r, &r], 3)
            } else {
                model_gen::concat(b, &[x, &r], axis)
            }
        }
        _ => {
            let max = rng.range(0, 1) == 0;
            let p = model_gen::pool(b, rng, x, max);
            model_gen::concat(b, &[&p, &p], 3)
        }
    }
}

/// 2–5 random ops with an ADD skip over a depthwise block.
fn chain(b: &mut Builder, rng: &mut Rng, x: &Act) -> Act {
    let mut cur = x.clone();
    for _ in 0..rng.range(2, 5) {
        cur = match rng.range(0, 6) {
            0 => model_gen::conv(b, rng, &cur),
            1 => model_gen::depthwise(b, rng, &cur, None),
            2 => {
                let max = rng.range(0, 1) == 0;
                model_gen::pool(b, rng, &cur, max)
            }
            3 => model_gen::resize(b, rng, &cur),
            4 => model_gen::pad(b, rng, &cur),
            5 => model_gen::requantize(b, rng, &cur),
            _ => {
                let q = model_gen::rand_q(rng);
                let d = model_gen::depthwise(b, rng, &cur, Some(q));
                model_gen::add(b, rng, &d, &cur)
            }
        };
        if cur.shape.iter().product::<usize>() > 4096 {
            cur = model_gen::pool(b, rng, &cur, true);
        }
    }
    cur
}

fn float_tensor(b: &mut Builder, shape: &[usize]) -> usize {
    b.g.tensors.push(Tensor {
        name: "f".into(),
        shape: shape.to_vec(),
        dtype: DType::Float32,
        quant: None,
        data: None,
    });
    b.g.tensors.len() - 1
}

/// QUANTIZE float32 → int8 as the graph's first op; the input tensor is float.
fn quantize_from_float(mut b: Builder, rng: &mut Rng, x: Act) -> (nanou_tflite::Graph, String) {
    let f = float_tensor(&mut b, &x.shape);
    b.g.tensors[x.t].quant = Some(Quantization::per_tensor(x.q.scale, x.q.zp));
    b.desc.push(format!("QUANTIZE f32→int8 {:?}", x.q));
    b.op(OpKind::Quantize, vec![Some(f)], vec![x.t]);
    let y = model_gen::pool(&mut b, rng, &x, true);
    b.finish(f, y.t)
}

/// DEQUANTIZE int8 → float32 as the graph's last op.
fn dequantize_to_float(mut b: Builder, rng: &mut Rng, x: Act) -> (nanou_tflite::Graph, String) {
    let d = model_gen::requantize(&mut b, rng, &x);
    let f = float_tensor(&mut b, &d.shape);
    b.desc.push(format!("DEQUANTIZE {:?}", d.q));
    b.op(OpKind::Dequantize, vec![Some(d.t)], vec![f]);
    b.finish(x.t, f)
}

/// A batch of inputs: random, with one constant sample, in the input's dtype.
fn batch_input(rng: &mut Rng, model: &Model) -> NpyArray {
    let info = model.input();
    let n: usize = info.shape.iter().product();
    let mut shape = info.shape.clone();
    shape[0] *= BATCH;
    if info.dtype == DType::Float32 {
        let q = info.quant.unwrap_or(nanou_kernels::quant::QuantParams {
            scale: 1.0,
            zero_point: 0,
        });
        let _ = q;
        let scale = rng.log_uniform(1e-3, 1.0) as f32;
        let data: Vec<u8> = (0..n * BATCH)
            .flat_map(|_| ((rng.unit() as f32 - 0.5) * 320.0 * scale).to_le_bytes())
            .collect();
        return NpyArray {
            dtype: NpyDType::Float32,
            shape,
            data,
        };
    }
    let mut v = rng.i8s(n * (BATCH - 1));
    v.extend(std::iter::repeat_n(rng.pick(&[-128i8, 0, 127]), n));
    NpyArray::from_i8(shape, &v)
}

#[test]
fn random_models_match_litert_builtin_ref_and_tflm() {
    let Some(py) = oracle_python("random_models_match_litert_builtin_ref_and_tflm") else {
        return;
    };
    let dir = scratch_dir("differential");
    let mut jobs = Vec::new();
    let mut ours = Vec::new();
    let mut failures = Vec::new();
    for case in 0..CASES {
        let mut rng = Rng(0xd1ff_0000 + case);
        let (graph, desc) = build(case % KINDS, &mut rng);
        let bytes = nanou_tflite::write(&graph)
            .unwrap_or_else(|e| panic!("case {case} ({desc}): write: {e}"));
        let model_path = dir.join(format!("case{case}.tflite"));
        std::fs::write(&model_path, &bytes).unwrap();
        let mut model = match Model::from_bytes(&bytes) {
            Ok(m) => m,
            Err(e) => {
                failures.push(format!("case {case} ({desc}): engine rejects: {e}"));
                continue;
            }
        };
        let x = batch_input(&mut rng, &model);
        let (isz, osz) = (model.input().byte_len(), model.output().byte_len());
        // Every SIMD build must give the same bytes; the common output meets the oracles below.
        let y = on_every_simd_level(|| {
            let mut y = vec![0u8; BATCH * osz];
            for (xi, yi) in x.data.chunks_exact(isz).zip(y.chunks_exact_mut(osz)) {
                model.run_bytes(xi, yi).unwrap();
            }
            y
        });
        let y = match y {
            Ok(y) => y,
            Err(e) => {
                failures.push(format!("case {case} ({desc}): {e}"));
                continue;
            }
        };
        let input = dir.join(format!("case{case}.x.npy"));
        x.write(&input).unwrap();
        jobs.push(Job {
            model: model_path,
            input,
            tflm: true,
        });
        ours.push((case, desc, y));
    }
    let outs = run_oracle(&py, &dir, &jobs);
    let (mut tflm_ran, mut tflm_skipped, mut fc_divergent) = (0, Vec::new(), 0);
    for ((case, desc, y), out) in ours.iter().zip(&outs) {
        match &out.litert {
            Err(e) => failures.push(format!("case {case} ({desc}): LiteRT failed: {e}")),
            Ok(r) => {
                let (n, max) = diff(y, &r.data);
                if n > 0 {
                    failures.push(format!(
                        "case {case} ({desc}): {n}/{} bytes differ from LiteRT, max {max} LSB",
                        y.len()
                    ));
                }
            }
        }
        match out.tflm.as_ref().unwrap() {
            Err(e) => tflm_skipped.push(format!("case {case}: {}", e.lines().last().unwrap_or(""))),
            Ok(r) => {
                tflm_ran += 1;
                let (n, max) = diff(y, &r.data);
                // LiteRT 2.3's int8 FULLY_CONNECTED requantizes with single rounding, TFLM's
                // with double rounding: they disagree by 1 LSB near ties. The engine follows
                // LiteRT (checked exactly above), so only that divergence is tolerated here.
                // Likewise LOGISTIC: LiteRT tabulates an f32 sigmoid, TFLM uses gemmlowp fixed point.
                let known = desc.contains("FULLY_CONNECTED") || desc.contains("LOGISTIC");
                if n > 0 && known && max == 1 {
                    fc_divergent += 1;
                } else if n > 0 {
                    failures.push(format!(
                        "case {case} ({desc}): {n}/{} bytes differ from TFLM, max {max} LSB",
                        y.len()
                    ));
                }
            }
        }
    }
    eprintln!(
        "{} cases, {} compared with LiteRT, {tflm_ran} with TFLM ({} TFLM errors, {fc_divergent} FC/LOGISTIC cases where TFLM differs from LiteRT by 1 LSB), {} failures",
        CASES,
        outs.len(),
        tflm_skipped.len(),
        failures.len()
    );
    for s in tflm_skipped.iter().take(5) {
        eprintln!("  TFLM did not run {s}");
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures
            .iter()
            .take(30)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        outs.len() as u64 >= 500,
        "only {} cases reached the oracle",
        outs.len()
    );
}
