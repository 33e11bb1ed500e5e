//! Per-op time of the host engine on one input repeated vs on distinct random inputs (what a
//! batch through `nanou run` sees): `cargo run --release -p nanou-engine --example
//! profile_inputs [MODEL.tflite] [N]` (default TinyAgri, 1000 inputs),
//! alternating one run on the first input with one on the next distinct one. The gap shows the ops
//! whose time depends on the data (branches the predictor learns for a repeated input).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/models/TinyAgri.tflite").into()
    });
    let n: usize = args.next().map_or(Ok(1000), |s| s.parse())?;
    nanou_engine::apply_simd_env()?;
    let mut model = nanou_engine::Model::load(&path)?;
    let len = model.input().byte_len();
    // xorshift32: a different pseudo-random input per run.
    let mut state = 0x9e37_79b9_u32;
    let inputs: Vec<Vec<u8>> = (0..n)
        .map(|_| {
            (0..len)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 17;
                    state ^= state << 5;
                    (state >> 24) as u8
                })
                .collect()
        })
        .collect();
    // Per op, the median over the runs of one run's time: robust to preemption on a shared
    // machine. Both sets time one run per call, alternating, so they see the same load.
    let mut repeated: Vec<Vec<f64>> = Vec::new();
    let mut distinct: Vec<Vec<f64>> = Vec::new();
    let mut names = Vec::new();
    for x in &inputs {
        for (set, x) in [(&mut repeated, &inputs[0]), (&mut distinct, x)] {
            let steps = model.profile(x, 1)?;
            set.resize(steps.len(), Vec::new());
            names = steps.iter().map(|s| (s.0, s.1)).collect();
            for (v, (_, _, t)) in set.iter_mut().zip(steps) {
                v.push(t.as_secs_f64() * 1e6);
            }
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!("op  name                     repeated  distinct (median µs of {n} runs)");
    let (mut sum_r, mut sum_d) = (0.0, 0.0);
    for (((i, name), r), d) in names.iter().zip(&mut repeated).zip(&mut distinct) {
        let (r, d) = (median(r), median(d));
        println!("{i:>3} {name:<24} {r:>8.1} {d:>9.1}");
        (sum_r, sum_d) = (sum_r + r, sum_d + d);
    }
    println!("sum of medians               {sum_r:>8.1} {sum_d:>9.1}");
    Ok(())
}
