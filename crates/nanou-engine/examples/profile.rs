//! Per-step time of the host engine on a model: `cargo run --release -p nanou-engine
//! --example profile [MODEL.tflite] [ITERS]` (default TinyAgri, 500 runs).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/models/TinyAgri.tflite"
        )
        .into()
    });
    let iters: usize = args.next().map_or(Ok(500), |s| s.parse())?;
    nanou_engine::apply_simd_env()?;
    let mut model = nanou_engine::Model::load(&path)?;
    let x: Vec<u8> = (0..model.input().byte_len())
        .map(|i| ((i * 2_654_435_761usize) >> 13) as u8)
        .collect();
    let steps = model.profile(&x, iters)?;
    let total: f64 = steps.iter().map(|s| s.2.as_secs_f64()).sum();
    let mut by_op: Vec<(&str, f64)> = Vec::new();
    for (i, name, t) in &steps {
        println!(
            "{i:>3} {name:<24} {:>8.1} µs",
            t.as_secs_f64() * 1e6 / iters as f64
        );
        match by_op.iter_mut().find(|(n, _)| n == name) {
            Some(e) => e.1 += t.as_secs_f64(),
            None => by_op.push((name, t.as_secs_f64())),
        }
    }
    for (name, t) in by_op {
        println!(
            "{name:<24} {:>8.1} µs ({:.0} %)",
            t * 1e6 / iters as f64,
            100.0 * t / total
        );
    }
    println!(
        "total {:.1} µs per run (mean of per-step sums over {iters} runs)",
        total * 1e6 / iters as f64
    );
    // Median of whole runs: robust to preemption on a shared machine, like bench/litert_bench.py.
    let mut y = vec![0u8; model.output().byte_len()];
    let mut runs: Vec<f64> = (0..iters)
        .map(|_| {
            let t = std::time::Instant::now();
            model.run_bytes(&x, &mut y).expect("run");
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    println!(
        "median {:.1} µs per run, min {:.1} µs",
        runs[iters / 2],
        runs[0]
    );
    Ok(())
}
