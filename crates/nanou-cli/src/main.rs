//! `nanou`: terrain segmentation from training data to a $10 microcontroller.

#[macro_use]
mod console;
mod cmd;
mod device;
mod replace;
mod run_dir;
mod stop;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "nanou", version, about = "Train, quantize and deploy tiny terrain-segmentation models")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate synthetic terrain frames with masks (canonical layout + split.json).
    Synth(cmd::synth::Args),
    /// Convert a real dataset (BotanicGarden, TinyAgri, RUGD, RELLIS-3D, folder) to the canonical layout.
    Prepare(cmd::prepare::Args),
    /// Train the BU-Net teacher or the Nano-U student (QAD), resumable.
    Train(cmd::train::Args),
    /// Export a trained Nano-U student checkpoint to an INT8 .tflite.
    Export(cmd::export::Args),
    /// Score a .tflite (host engine, vs LiteRT) or a checkpoint on a dataset split.
    Eval(cmd::eval::Args),
    /// Mask and overlay PNGs for images, with an INT8 .tflite.
    Predict(cmd::predict::Args),
    /// synth → teacher → student QAD → export → eval → report, resumable.
    Pipeline(cmd::pipeline::Args),
    /// Run an INT8 .tflite on .npy tensors or an image with the host engine.
    Run(cmd::run::Args),
    /// Show ops, tensors, quantization, parameters and the static memory plan.
    Inspect(cmd::inspect::Args),
    /// Grouped K-fold cross-validation of the distillation settings (T, α), resumable, parallel.
    Cv(cmd::cv::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    // Before any worker thread starts: training frees and reallocates large tensors constantly.
    nanou_flex_ops::allocator::keep_freed_memory();
    // NANOU_SIMD forces the kernels' SIMD build; a bad value stops every verb, not just some.
    let result = nanou_engine::apply_simd_env().map_err(anyhow::Error::from).and_then(|_| dispatch(cli.command));
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            let status = stop::exit_status(&err);
            if status != 141 {
                // Best effort: stderr may be the pipe that closed.
                let _ = errln!("error: {}", error_text(&err));
            }
            std::process::ExitCode::from(status)
        }
    }
}

/// The error and its causes, outermost first, joined by ": ", each cause said once: many
/// errors quote their source in their own message (`reading X: {source}`) and also return it
/// as their source, which `{:#}` would print a second time.
fn error_text(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let msg = cause.to_string();
        if text.contains(&msg) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&msg);
    }
    text
}

/// Runs the verb.
fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Synth(a) => cmd::synth::run(a),
        Command::Prepare(a) => cmd::prepare::run(a),
        Command::Train(a) => cmd::train::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Predict(a) => cmd::predict::run(a),
        Command::Pipeline(a) => cmd::pipeline::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Cv(a) => cmd::cv::run(a),
    }
}
