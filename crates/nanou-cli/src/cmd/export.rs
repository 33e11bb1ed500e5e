//! `nanou export --checkpoint CKPT --out model.tflite [--data DIR]`: INT8 TFLite of a student.

use std::path::PathBuf;

use anyhow::Context;
use nanou_data::{Dataset, LoadOptions, Split};
use nanou_export::{Calibration, ExportRequest, export_checkpoint, write_model};
use nanou_io::{Role, refuse_overlap};

/// Arguments of `nanou export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Student checkpoint (e.g. runs/student/best.ckpt).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Output `.tflite`.
    #[arg(long)]
    pub out: PathBuf,
    /// Dataset root whose val split calibrates a checkpoint without QAT observers.
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Calibrate on `--data` even when the checkpoint has QAT observers (PTQ instead of QAT ranges).
    #[arg(long, requires = "data")]
    pub recalibrate: bool,
    /// Append a LOGISTIC op (int8 probabilities) after the logits.
    #[arg(long)]
    pub sigmoid: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs = vec![Role::new("--checkpoint", &args.checkpoint)];
    if let Some(d) = &args.data {
        inputs.push(Role::new("--data", d));
    }
    refuse_overlap(Role::new("--out", &args.out), &inputs)?;
    let val = match &args.data {
        Some(root) => Some(
            Dataset::open(root, Split::Val, &LoadOptions::default())
                .with_context(|| format!("loading the val split of {} for calibration", root.display()))?,
        ),
        None => None,
    };
    let root = args.data.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
    let req = ExportRequest {
        checkpoint: &args.checkpoint,
        calibration: val.as_ref().map(|d| (d.samples(), root.as_str())),
        recalibrate: args.recalibrate,
        sigmoid: args.sigmoid,
    };
    let exported = export_checkpoint(&req)?;
    crate::replace::refuse_replacing_other("--out", &args.out, &crate::replace::TFLITE)?;
    write_model(&args.out, &exported.bytes)?;
    let constants: usize = exported.graph.tensors.iter().filter(|t| t.is_constant()).map(|t| t.byte_len()).sum();
    let calibration = match &exported.calibration {
        Calibration::QatObservers => "QAT observers".to_string(),
        Calibration::ValSplit { images, .. } => format!("PTQ on {images} val images"),
    };
    if args.json {
        outln!(
            "{}",
            serde_json::json!({
                "model": args.out, "ops": exported.graph.operators.len(), "bytes": exported.bytes.len(),
                "constant_bytes": constants, "calibration": calibration,
            })
        )
    } else {
        outln!(
            "exported {} ({} ops, {} bytes, {constants} B constants, ranges from {calibration})",
            args.out.display(),
            exported.graph.operators.len(),
            exported.bytes.len()
        )
    }
}
