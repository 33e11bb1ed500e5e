//! `nanou synth`: procedural terrain frames with exact masks, in the canonical split layout.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nanou_data::synth::{Preset, SynthConfig, describe, generate};

/// Arguments of `nanou synth`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (must be absent or empty); receives {train,val,test}/{img,mask} and split.json,
    /// all at once when complete (built beside it, then renamed).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of sequences ("videos"); whole sequences go to one split (70/20/10).
    #[arg(long, default_value_t = 20)]
    pub sequences: usize,
    /// Frames per sequence.
    #[arg(long, default_value_t = 50)]
    pub frames: usize,
    /// Master seed; the same seed gives the same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scene preset: garden (paths through lawns and bushes) or field (soil lane between crop rows).
    #[arg(long, default_value = "garden", value_parser = parse_preset)]
    pub preset: Preset,
    /// Skip the JPEG round trip (quality 25–85) that mimics the OV2640's output.
    #[arg(long)]
    pub no_jpeg: bool,
    /// Probability that a train mask gets SAM-like noise (1-px erosion/dilation or holes).
    #[arg(long, default_value_t = 0.0)]
    pub label_noise: f32,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

fn parse_preset(s: &str) -> Result<Preset, String> {
    s.parse()
}

fn progress(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} frames {per_sec} eta {eta}")
                .expect("static template is valid"),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// Generates the dataset and prints a one-line summary.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = SynthConfig {
        sequences: args.sequences,
        frames: args.frames,
        seed: args.seed,
        preset: args.preset,
        jpeg: !args.no_jpeg,
        label_noise: args.label_noise,
        ..SynthConfig::default()
    };
    // Counts are checked against their limits before anything is sized from them.
    nanou_data::synth::validate(&cfg)?;
    let bar = progress((cfg.sequences * cfg.frames) as u64);
    let start = Instant::now();
    let s = generate(&args.out, &cfg, &|| bar.inc(1)).with_context(|| format!("synth into {}", args.out.display()))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let total: usize = s.frames.iter().sum();
    if args.json {
        let v = serde_json::json!({
            "out": args.out, "command": describe(&cfg), "frames": total,
            "frames_train_val_test": s.frames, "sequences_train_val_test": s.sequences,
            "path_fraction": s.path_fraction, "empty_masks": s.empty_masks, "seconds": secs,
        });
        outln!("{v}")
    } else {
        outln!(
            "synth: {total} frames ({} preset; train/val/test {}/{}/{} frames, {}/{}/{} sequences) -> {} in {secs:.1} s ({:.0} frames/s); path {:.1} % of pixels, {} empty masks",
            cfg.preset.name(),
            s.frames[0],
            s.frames[1],
            s.frames[2],
            s.sequences[0],
            s.sequences[1],
            s.sequences[2],
            args.out.display(),
            total as f64 / secs.max(1e-9),
            100.0 * s.path_fraction,
            s.empty_masks
        )
    }
}
