//! `nanou predict MODEL.tflite IMAGE... --out DIR`: a mask PNG and an overlay PNG per image,
//! through the one preprocessing path (`nanou_data::preprocess`) and the host INT8 engine.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use nanou_data::image_file::read_rgb_resized;
use nanou_data::preprocess::quantize_input;
use nanou_data::{INPUT_H, INPUT_W};
use nanou_engine::Model;
use nanou_eval::overlay::{mask_png, overlay_png};
use nanou_eval::{Int8Threshold, OutputDomain};
use nanou_export::{LOGISTIC_OUTPUT, read_manifest};

/// Arguments of `nanou predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// INT8 `.tflite` model (e.g. from `nanou export`).
    pub model: PathBuf,
    /// Images (PNG/JPEG, any size: resized to 60×80 like the training data).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Output folder: `<stem>.mask.png` and `<stem>.overlay.png` per image.
    #[arg(long)]
    pub out: PathBuf,
    /// Probability threshold.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.model.extension().is_none_or(|e| e != "tflite") {
        bail!("{}: predict runs INT8 .tflite models; export a checkpoint first with `nanou export`", args.model.display());
    }
    let mut engine = Model::load(&args.model).with_context(|| format!("loading {}", args.model.display()))?;
    let (input, output) = (engine.input().clone(), engine.output().clone());
    if input.shape != [1, INPUT_H, INPUT_W, 3] || output.shape != [1, INPUT_H, INPUT_W, 1] {
        bail!("{}: expects a 1×60×80×3 → 1×60×80×1 model, got {:?} → {:?}", args.model.display(), input.shape, output.shape);
    }
    let in_q = input.quant.context("model input is not quantized")?;
    let out_q = output.quant.context("model output is not quantized")?;
    let graph = nanou_tflite::read_file(&args.model)?;
    let probability = match read_manifest(&graph).and_then(|m| m["output"]["domain"].as_str().map(str::to_string)) {
        Some(d) => d == "probability",
        None => out_q == LOGISTIC_OUTPUT,
    };
    let domain = if probability { OutputDomain::Probability } else { OutputDomain::Logit };
    let cut = Int8Threshold::new(args.threshold, out_q, domain)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut positive = 0usize;
    for path in &args.images {
        let rgb = load_rgb(path)?;
        let x = quantize_input(&rgb, in_q);
        let mut y = vec![0i8; INPUT_H * INPUT_W];
        engine.run(&x, &mut y).with_context(|| format!("engine on {}", path.display()))?;
        let pred: Vec<bool> = y.iter().map(|&q| cut.is_positive(q)).collect();
        positive += pred.iter().filter(|&&p| p).count();
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
        let (w, h) = (INPUT_W as u32, INPUT_H as u32);
        write(&args.out.join(format!("{stem}.mask.png")), &mask_png(&pred, w, h)?)?;
        write(&args.out.join(format!("{stem}.overlay.png")), &overlay_png(&rgb, &pred, None, w, h)?)?;
    }
    let total = args.images.len() * INPUT_H * INPUT_W;
    println!(
        "predicted {} image(s) into {} ({:.1}% of pixels traversable)",
        args.images.len(),
        args.out.display(),
        100.0 * positive as f64 / total as f64
    );
    Ok(())
}

/// Decodes an image by its content and resizes it to 60×80 RGB8 with the training data's resize.
fn load_rgb(path: &Path) -> anyhow::Result<Vec<u8>> {
    let (rgb, note) = read_rgb_resized(path, INPUT_W, INPUT_H)?;
    if let Some(note) = note {
        eprintln!("warning: {note}");
    }
    Ok(rgb)
}

fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}
