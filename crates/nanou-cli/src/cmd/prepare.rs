//! `nanou prepare --format F --src DIR --out DIR`: a real dataset in its official layout →
//! the canonical `{train,val,test}/{img,mask}` layout with `split.json` (whole sequences per
//! split) and `prepare.json`. All the work is `nanou_data::formats`; this verb parses options
//! and shows progress.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nanou_data::formats::{Format, MapChoice, Plan, PrepareOptions, parse_rgb, parse_size};
use nanou_io::{Role, refuse_overlap};

/// Arguments of `nanou prepare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Source format: botanic-garden, tinyagri, rugd, rellis or folder.
    #[arg(long)]
    pub format: Format,
    /// Source folder in the format's official layout.
    #[arg(long)]
    pub src: PathBuf,
    /// Output folder (absent or empty unless --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Class map: preset `path-only` (default) or `drivable`, or a TOML/JSON map file.
    #[arg(long)]
    pub map: Option<MapChoice>,
    /// Resize to HxW (e.g. 60x80): images by area/bilinear, masks by majority vote.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(usize, usize)>,
    /// BotanicGarden colour masks: RGB of road (repeatable), e.g. 248,249,172. Selects
    /// colour-mask mode (SRC/img + SRC/mask) instead of LabelMe JSON.
    #[arg(long = "road-color", value_parser = parse_rgb)]
    pub road_color: Vec<[u8; 3]>,
    /// Raw mask value for ignored pixels (1..=254); default writes them as 0.
    #[arg(long)]
    pub ignore_value: Option<u8>,
    /// Turn warnings (non-binary masks, skipped LabelMe shapes) into errors.
    #[arg(long, conflicts_with = "lenient")]
    pub strict: bool,
    /// Unknown classes → ignore and unpaired files → skipped, with counted warnings.
    #[arg(long)]
    pub lenient: bool,
    /// Replace a non-empty --out; the old one moves to OUT.old-<time> (it is never deleted).
    #[arg(long)]
    pub force: bool,
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs = vec![Role::new("--src", &args.src)];
    if let Some(MapChoice::File(map)) = &args.map {
        inputs.push(Role::new("--map", map));
    }
    refuse_overlap(Role::new("--out", &args.out), &inputs)?;
    let opts = PrepareOptions {
        map: args.map,
        size: args.size,
        strict: args.strict,
        lenient: args.lenient,
        force: args.force,
        road_colours: args.road_color,
        ignore_value: args.ignore_value,
        ..PrepareOptions::new(args.format)
    };
    let plan = Plan::new(&args.src, &opts)
        .with_context(|| format!("reading {} as {}", args.src.display(), args.format))?;
    let bar = progress_bar(plan.len());
    bar.set_message(format!("{} sequences", plan.sequences()));
    let summary = plan.execute(&args.out, &|| bar.inc(1));
    bar.finish_and_clear();
    let summary = summary.with_context(|| format!("writing {}", args.out.display()))?;
    for w in &summary.warnings {
        errln!("warning: {w}")?;
    }
    outln!("{summary}")
}

fn progress_bar(n: usize) -> ProgressBar {
    let bar = ProgressBar::new(n as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("prepare {pos}/{len} [{bar:30}] {msg} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}
