//! `nanou run`: run an INT8 `.tflite` on `.npy` tensors or an image with the host engine.

use std::path::PathBuf;

use anyhow::{Context, bail};
use nanou_engine::Model;
use nanou_engine::npy::{NpyArray, NpyDType};
use nanou_io::{Role, refuse_overlap};
use nanou_tflite::DType;

/// Arguments of `nanou run`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The INT8 `.tflite` model.
    pub model: PathBuf,
    /// Input `.npy`: int8 NHWC (batch N allowed), or uint8 RGB quantized with the model's
    /// input parameters through the one preprocessing path.
    #[arg(long, conflicts_with = "image", required_unless_present = "image")]
    pub input: Option<PathBuf>,
    /// Input image (PNG/JPEG), resized and quantized by `nanou_data::preprocess`.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Output `.npy` (int8, N × output shape).
    #[arg(long)]
    pub output: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Threads the batch is split over (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs = vec![Role::new("MODEL", &args.model)];
    for (flag, path) in [("--input", &args.input), ("--image", &args.image)] {
        if let Some(p) = path {
            inputs.push(Role::new(flag, p));
        }
    }
    refuse_overlap(Role::new("--output", &args.output), &inputs)?;
    crate::replace::refuse_replacing_other("--output", &args.output, &crate::replace::NPY)?;
    let model = Model::load(&args.model)?;
    let info = model.input().clone();
    if info.dtype != DType::Int8 || model.output().dtype != DType::Int8 {
        bail!(
            "{}: `nanou run` needs int8 input and output, model has {:?} → {:?}",
            args.model.display(),
            info.dtype,
            model.output().dtype
        );
    }
    let x = match (&args.input, &args.image) {
        (Some(p), _) => input_from_npy(p, &info)?,
        (None, Some(p)) => input_from_image(p, &info)?,
        (None, None) => unreachable!("clap requires --input or --image"),
    };
    let n = x.len() / info.byte_len();
    if n == 0 {
        let what = args.input.as_ref().map_or_else(|| "the input".to_string(), |p| p.display().to_string());
        bail!("{what} holds 0 samples: nothing to run, no output written");
    }
    // The output can be larger than the input: size it checked, and fail rather than abort.
    let out_len = n
        .checked_mul(model.output().byte_len())
        .with_context(|| format!("{n} samples × {} output bytes overflow", model.output().byte_len()))?;
    let mut y = Vec::new();
    y.try_reserve_exact(out_len)
        .with_context(|| format!("cannot allocate {out_len} output bytes for {n} samples"))?;
    y.resize(out_len, 0i8);
    let start = std::time::Instant::now();
    super::threads::with_threads(args.threads, || Ok(model.run_batch_parallel(&x, &mut y)?))?;
    let elapsed = start.elapsed();
    let mut shape = model.output().shape.clone();
    shape[0] *= n;
    // Atomically: a full disk or a kill never leaves a truncated .npy under its final name.
    nanou_io::write_atomic(&args.output, &NpyArray::i8_file_bytes(&shape, &y))?;
    let zero = zero_level(model.output());
    let positive = y.iter().filter(|&&v| i32::from(v) > zero).count();
    let us = elapsed.as_secs_f64() * 1e6 / n as f64;
    if args.json {
        let j = serde_json::json!({
            "model": args.model, "output": args.output, "samples": n, "output_shape": shape,
            "us_per_sample": us, "positive_fraction": positive as f64 / y.len() as f64,
        });
        outln!("{j}")
    } else {
        outln!(
            "nanou run: {n} sample(s) through {} → {} {:?}, {us:.0} µs/sample, {:.1}% of outputs > 0",
            args.model.display(),
            args.output.display(),
            shape,
            100.0 * positive as f64 / y.len().max(1) as f64
        )
    }
}

/// The quantized value of real 0: outputs above it are positive (a logit > 0: traversable).
fn zero_level(info: &nanou_engine::TensorInfo) -> i32 {
    info.quant.map_or(0, |q| q.zero_point)
}

/// Checks an `.npy` against the model input and returns int8 samples back to back.
fn input_from_npy(
    path: &std::path::Path,
    info: &nanou_engine::TensorInfo,
) -> anyhow::Result<Vec<i8>> {
    let a = NpyArray::read(path)?;
    let sample = &info.shape[1..];
    let ok_shape = a.shape.len() == info.shape.len() && a.shape[1..] == *sample
        || a.shape.len() + 1 == info.shape.len() && a.shape[..] == *sample;
    if !ok_shape {
        bail!(
            "{}: shape {:?} does not match the model input {:?} (N × {:?})",
            path.display(),
            a.shape,
            info.shape,
            sample
        );
    }
    match a.dtype {
        NpyDType::Int8 => Ok(a.into_i8().expect("int8")),
        NpyDType::UInt8 => {
            let q = info
                .quant
                .with_context(|| format!("{}: model input is not quantized", path.display()))?;
            Ok(nanou_data::preprocess::quantize_input(&a.data, q))
        }
        NpyDType::Float32 => bail!(
            "{}: float32 input; give int8 (quantized) or uint8 RGB",
            path.display()
        ),
    }
}

/// Decodes an image, resizes it to the model input and quantizes it (the one preprocessing path).
fn input_from_image(
    path: &std::path::Path,
    info: &nanou_engine::TensorInfo,
) -> anyhow::Result<Vec<i8>> {
    let [_, h, w, c] = info.shape[..] else {
        bail!("model input {:?} is not NHWC", info.shape)
    };
    if c != 3 {
        bail!("model input has {c} channels; --image needs an RGB model");
    }
    let (rgb, note) = nanou_data::image_file::read_rgb_resized(path, w, h)?;
    if let Some(note) = note {
        errln!("warning: {note}")?;
    }
    let q = info.quant.with_context(|| "model input is not quantized")?;
    Ok(nanou_data::preprocess::quantize_input(&rgb, q))
}
