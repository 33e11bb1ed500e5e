//! `nanou eval --model (model.tflite | CKPT) --data DIR --split test [--json] [--threads N]`: pooled metrics,
//! image-wise mIoU, per-sequence breakdown, threshold sweep; for `.tflite` also the share of
//! INT8 pixels identical to LiteRT BUILTIN_REF. The scoring is `nanou_score`.

use std::path::PathBuf;

use nanou_score::{evaluate, load_split, parse_split};

/// Arguments of `nanou eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// An INT8 `.tflite` (run by the host engine) or a training checkpoint (float / QAT twin).
    #[arg(long)]
    pub model: PathBuf,
    /// Dataset root.
    #[arg(long)]
    pub data: PathBuf,
    /// Split to score.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Probability threshold.
    #[arg(long, default_value_t = 0.5)]
    pub threshold: f32,
    /// Skip the LiteRT comparison even when the oracle venv is present.
    #[arg(long)]
    pub no_oracle: bool,
    /// Print the full result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Threads that decode the split and run the engine over it (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let split = parse_split(&args.split)?;
    let outcome = super::threads::with_threads(args.threads, || {
        let data = load_split(&args.data, split)?;
        evaluate(&args.model, data.samples(), args.threshold, !args.no_oracle)
    })?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&outcome)?)
    } else {
        outln!("{}", outcome.one_line(&args.split))
    }
}
