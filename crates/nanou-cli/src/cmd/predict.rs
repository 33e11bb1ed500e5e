//! `nanou predict MODEL.tflite IMAGE... --out DIR`: a mask PNG and an overlay PNG per image,
//! through the one preprocessing path (`nanou_data::preprocess`) and the host INT8 engine.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use nanou_data::image_file::read_rgb_resized;
use nanou_data::preprocess::quantize_input;
use nanou_engine::Model;
use nanou_eval::overlay::{mask_png, overlay_png};
use nanou_eval::Int8Threshold;
use nanou_io::{Role, refuse_overlap, write_atomic};
use nanou_tflite::contract::{INPUT_H, INPUT_SHAPE, INPUT_W, OUTPUT_SHAPE, OutputDomain};

/// Arguments of `nanou predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// INT8 `.tflite` model (e.g. from `nanou export`).
    pub model: PathBuf,
    /// Images (PNG/JPEG, any size: resized to 60×80 like the training data).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Output folder: `<stem>.mask.png` and `<stem>.overlay.png` per image (two images with
    /// one stem are refused: the second would overwrite the first).
    #[arg(long)]
    pub out: PathBuf,
    /// Probability threshold.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
    /// Replace masks and overlays already in --out (without it, any is refused before work).
    #[arg(long)]
    pub force: bool,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !nanou_tflite::is_tflite_file(&args.model) {
        bail!("{}: predict runs INT8 .tflite models; export a checkpoint first with `nanou export`", args.model.display());
    }
    if args.out.is_file() {
        bail!("--out {} is a file: predict writes a folder of mask and overlay PNGs", args.out.display());
    }
    if nanou_data::layout::is_sample_folder(&args.out) {
        bail!(
            "--out {} is a dataset's image or mask folder: masks and overlays written there would be read as samples and break its image/mask pairing; predict into a folder outside the dataset",
            args.out.display()
        );
    }
    let outputs = output_names(&args.out, &args.images)?;
    refuse_overlaps(&args.model, &args.images, &outputs)?;
    if !args.force
        && let Some(old) = outputs.iter().flat_map(|(m, o)| [m, o]).find(|p| p.symlink_metadata().is_ok())
    {
        bail!("{} exists; pass --force to replace the masks and overlays already in {}", old.display(), args.out.display());
    }
    let mut engine = Model::load(&args.model).with_context(|| format!("loading {}", args.model.display()))?;
    let (input, output) = (engine.input().clone(), engine.output().clone());
    if input.shape != INPUT_SHAPE || output.shape != OUTPUT_SHAPE {
        bail!("{}: expects a 1×60×80×3 → 1×60×80×1 model, got {:?} → {:?}", args.model.display(), input.shape, output.shape);
    }
    let in_q = input.quant.context("model input is not quantized")?;
    let out_q = output.quant.context("model output is not quantized")?;
    let graph = nanou_tflite::read_file(&args.model)?;
    let domain = OutputDomain::of(&graph, out_q);
    let cut = Int8Threshold::new(args.threshold, out_q, domain)?;
    // Every image decoded before the first file is written: one that fails leaves no outputs
    // of the others behind (at 60×80 an image is 14.4 KB).
    let images = args.images.iter().map(|p| load_rgb(p)).collect::<anyhow::Result<Vec<_>>>()?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut positive = 0usize;
    for ((path, rgb), (mask_path, overlay_path)) in args.images.iter().zip(images).zip(&outputs) {
        let x = quantize_input(&rgb, in_q);
        let mut y = vec![0i8; INPUT_H * INPUT_W];
        engine.run(&x, &mut y).with_context(|| format!("engine on {}", path.display()))?;
        let pred: Vec<bool> = y.iter().map(|&q| cut.is_positive(q)).collect();
        positive += pred.iter().filter(|&&p| p).count();
        let (w, h) = (INPUT_W as u32, INPUT_H as u32);
        write_atomic(mask_path, &mask_png(&pred, w, h)?)?;
        write_atomic(overlay_path, &overlay_png(&rgb, &pred, None, w, h)?)?;
    }
    let total = args.images.len() * INPUT_H * INPUT_W;
    outln!(
        "predicted {} image(s) into {} ({:.1}% of pixels traversable)",
        args.images.len(),
        args.out.display(),
        100.0 * positive as f64 / total as f64
    )
}

/// The mask and overlay path of every image, checked before any work: two images with one
/// stem would write the same files, and no output may replace the model or an image.
fn output_names(out: &Path, images: &[PathBuf]) -> anyhow::Result<Vec<(PathBuf, PathBuf)>> {
    let mut seen: BTreeMap<String, &Path> = BTreeMap::new();
    let mut names = Vec::with_capacity(images.len());
    for image in images {
        let stem = image.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "image".into());
        if let Some(first) = seen.insert(stem.clone(), image) {
            bail!(
                "{} and {} have the same stem `{stem}`: both would be written to {}; predict them into separate --out folders",
                first.display(),
                image.display(),
                out.join(format!("{stem}.mask.png")).display()
            );
        }
        names.push((out.join(format!("{stem}.mask.png")), out.join(format!("{stem}.overlay.png"))));
    }
    Ok(names)
}

/// No output file may be the model or an image (`--out` may hold the images: other names).
fn refuse_overlaps(model: &Path, images: &[PathBuf], outputs: &[(PathBuf, PathBuf)]) -> anyhow::Result<()> {
    let mut inputs = vec![Role::new("MODEL", model)];
    inputs.extend(images.iter().map(|p| Role::new("IMAGE", p)));
    for (mask, overlay) in outputs {
        refuse_overlap(Role::new("--out", mask), &inputs)?;
        refuse_overlap(Role::new("--out", overlay), &inputs)?;
    }
    Ok(())
}

/// Decodes an image by its content and resizes it to 60×80 RGB8 with the training data's resize.
fn load_rgb(path: &Path) -> anyhow::Result<Vec<u8>> {
    let (rgb, note) = read_rgb_resized(path, INPUT_W, INPUT_H)?;
    if let Some(note) = note {
        errln!("warning: {note}")?;
    }
    Ok(rgb)
}

