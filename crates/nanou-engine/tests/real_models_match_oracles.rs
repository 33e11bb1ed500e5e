//! Both published reference models, ≥100 inputs each: every output byte of the engine equals
//! LiteRT BUILTIN_REF and TFLM, on every SIMD build of the kernels the CPU has.

mod oracle_harness;

use nanou_engine::Model;
use nanou_engine::npy::NpyArray;
use oracle_harness::{Job, Rng, diff, on_every_simd_level, oracle_python, run_oracle, scratch_dir};

const MODELS: [&str; 2] = ["TinyAgri", "BotanicGarden"];

/// 101 inputs: 90 seeded random, the constants -128/0/127, and 8 smooth gradients.
fn inputs(h: usize, w: usize, c: usize) -> Vec<Vec<i8>> {
    let mut rng = Rng(0x5eed_0001);
    let mut xs: Vec<Vec<i8>> = (0..90).map(|_| rng.i8s(h * w * c)).collect();
    for v in [-128i8, 0, 127] {
        xs.push(vec![v; h * w * c]);
    }
    for g in 0..8 {
        let mut x = Vec::with_capacity(h * w * c);
        for y in 0..h {
            for xx in 0..w {
                for ch in 0..c {
                    let t = match g % 4 {
                        0 => xx as f64 / (w - 1) as f64,
                        1 => y as f64 / (h - 1) as f64,
                        2 => (xx + y) as f64 / (w + h - 2) as f64,
                        _ => ((xx as f64 / 7.0).sin() * (y as f64 / 5.0).cos() + 1.0) / 2.0,
                    };
                    let t = if g >= 4 { 1.0 - t } else { t };
                    let t = if ch % 2 == 1 { 1.0 - t } else { t };
                    x.push((t * 255.0 - 128.0).round() as i8);
                }
            }
        }
        xs.push(x);
    }
    xs
}

#[test]
fn reference_models_match_litert_and_tflm_bit_exactly() {
    let Some(py) = oracle_python("reference_models_match_litert_and_tflm_bit_exactly") else {
        return;
    };
    let dir = scratch_dir("real-models");
    let mut jobs = Vec::new();
    let mut ours = Vec::new();
    for name in MODELS {
        let path = nanou_testkit::model_path(name);
        let mut model = Model::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let s = model.input().shape.clone();
        let xs = inputs(s[1], s[2], s[3]);
        let flat: Vec<i8> = xs.concat();
        let y = on_every_simd_level(|| {
            let mut y = vec![0i8; xs.len() * model.output().byte_len()];
            model.run_batch(&flat, &mut y).unwrap();
            y
        })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
        let input = dir.join(format!("{name}.x.npy"));
        NpyArray::from_i8(vec![xs.len(), s[1], s[2], s[3]], &flat)
            .write(&input)
            .unwrap();
        jobs.push(Job {
            model: path,
            input,
            tflm: true,
        });
        ours.push((name, y));
    }
    let outs = run_oracle(&py, &dir, &jobs);
    let mut failures = Vec::new();
    for ((name, y), out) in ours.iter().zip(&outs) {
        let y: Vec<u8> = y.iter().map(|&v| v as u8).collect();
        for (oracle, r) in [
            ("LiteRT BUILTIN_REF", Some(&out.litert)),
            ("TFLM", out.tflm.as_ref()),
        ] {
            let r = r
                .unwrap()
                .as_ref()
                .unwrap_or_else(|e| panic!("{name}: {oracle} failed: {e}"));
            let (n, max) = diff(&y, &r.data);
            eprintln!(
                "{name} vs {oracle}: {n} of {} bytes differ, max {max} LSB",
                y.len()
            );
            if n > 0 {
                failures.push(format!(
                    "{name} vs {oracle}: {n} bytes differ (max {max} LSB)"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
