//! Per-inference time of the host engine through the library, for `bench/host_latency.sh`:
//! `cargo run --release -p nanou-engine --example latency -- MODEL.tflite INPUT.npy [ITERS]`.
//! Runs the first sample of the int8 `INPUT.npy` `ITERS` times (default 2,000, after a warm-up
//! of a tenth) and prints one JSON line with the minimum and median µs per `run`, and the mean
//! µs per sample of one `run_batch` over every sample of the file.

use nanou_engine::npy::NpyArray;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(model), Some(input)) = (args.next(), args.next()) else {
        return Err("usage: latency MODEL.tflite INPUT.npy [ITERS]".into());
    };
    let iters: usize = args.next().map_or(Ok(2000), |s| s.parse())?;
    nanou_engine::apply_simd_env()?;
    let mut model = nanou_engine::Model::load(&model)?;
    let a = NpyArray::read(std::path::Path::new(&input))?;
    let x = a.as_i8().ok_or("input .npy must be int8")?;
    let batch = &x[..];
    let x = x.get(..model.input().byte_len()).ok_or("input .npy holds less than one sample")?;
    let mut y = vec![0i8; model.output().byte_len()];
    for _ in 0..iters.div_ceil(10) {
        model.run(x, &mut y)?;
    }
    let mut runs: Vec<f64> = (0..iters.max(1))
        .map(|_| {
            let t = std::time::Instant::now();
            model.run(x, &mut y).expect("run");
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    let n = batch.len() / x.len();
    let mut ys = vec![0i8; n * y.len()];
    let t = std::time::Instant::now();
    model.run_batch(&batch[..n * x.len()], &mut ys)?;
    let batch_us = t.elapsed().as_secs_f64() * 1e6 / n as f64;
    println!(
        "{{\"isa\": \"{}\", \"iters\": {}, \"min_us\": {:.1}, \"median_us\": {:.1}, \"batch\": {n}, \"batch_us_per_sample\": {batch_us:.1}}}",
        nanou_kernels::fast_path_isa(),
        runs.len(),
        runs[0],
        runs[runs.len() / 2]
    );
    Ok(())
}
