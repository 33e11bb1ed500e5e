//! `nanou train teacher|student`: BU-Net on hard labels, Nano-U by quantization-aware
//! distillation; checkpoints every epoch, `--resume`, Ctrl-C saves and exits (130).
//!
//! `--out` is owned: locked for the whole run (a second process is told the pid that holds
//! it), and a folder that already holds a run is refused unless `--resume` continues it or
//! `--force` moves it to `OUT.old-<time>`. `--continue` (what `nanou cv` jobs pass) carries on
//! with whatever `--out` holds, and returns at once when the job is done, so a scheduler may
//! run the same command again after a failure or a cancel.
//!
//! Decoder-only transfer: `nanou train student --init SRC/best.ckpt --freeze encoder --data NEW`
//! starts from a trained student and keeps enc1..enc3 fixed (`nanou_train::run::freeze`). `--score-out FILE` scores the selected checkpoint on the data's
//! `test` split afterwards and writes the scores atomically (what `nanou cv` jobs do).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nanou_data::{Dataset, LoadOptions, Split};
use nanou_train::cv::{FoldResult, path_from};
use nanou_io::{Role, RunLock, refuse_overlap};
use nanou_train::{
    Checkpoint, Event, Freeze, ModelKind, RunContents, RunSpec, StudentInit, TrainConfig, TrainSummary, continue_flag, job_done, run_contents,
    train_student_from, train_teacher,
};

use crate::device::{DeviceArg, device};
use crate::stop::{self, unfinished};

/// Which network to train.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Phase {
    /// The BU-Net teacher (hard labels).
    Teacher,
    /// The Nano-U student (QAD from `--teacher`).
    Student,
}

/// Arguments of `nanou train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// teacher or student.
    #[arg(value_enum)]
    pub phase: Phase,
    /// Dataset root (`train/`, `val/` folders).
    #[arg(long)]
    pub data: PathBuf,
    /// Output directory (checkpoints, metrics.csv, curves.png, manifest.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Preset TOML (see presets/); defaults to the default recipe, presets/default.toml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Teacher checkpoint (student only), e.g. runs/teacher/best.ckpt.
    #[arg(long)]
    pub teacher: Option<PathBuf>,
    /// Continue from OUT/last.ckpt (also a finished run, with a larger --epochs; an early-stopped
    /// run stays stopped).
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Start afresh in an --out that holds a run: the old run moves to OUT.old-<time> (it is
    /// never deleted).
    #[arg(long)]
    pub force: bool,
    /// Carry on with whatever --out holds: return at once if the job is done (its --score-out
    /// exists; without --score-out, a finished run), else resume a run, move stranded
    /// checkpoints aside, or start. A finished run is not extended: use --resume for that.
    #[arg(long = "continue", conflicts_with_all = ["resume", "force"])]
    pub carry_on: bool,
    /// Override the number of epochs.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Override the seed (with `[restarts]`, the first candidate's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the distillation temperature T (student only).
    #[arg(long)]
    pub temperature: Option<f32>,
    /// Override the distillation weight α (student only).
    #[arg(long)]
    pub alpha: Option<f32>,
    /// Start the student from this student checkpoint (weights and observers), e.g. a model
    /// trained on another terrain.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// With --init, keep part of the student fixed: `encoder` (enc1..enc3; the bottleneck and
    /// the decoder dec1..dec3 + head train), `encoder-and-bottleneck` (only the decoder trains),
    /// or `none`.
    #[arg(long, value_parser = parse_freeze)]
    pub freeze: Option<Freeze>,
    /// After training, score the selected checkpoint on the data's `test` split and write the
    /// scores to this JSON file (atomically; student only).
    #[arg(long)]
    pub score_out: Option<PathBuf>,
    /// Compute device.
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceArg,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

fn parse_freeze(s: &str) -> Result<Freeze, String> {
    s.parse().map_err(|e: nanou_train::TrainError| e.to_string())
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => TrainConfig::from_toml_file(path)?,
        None => TrainConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(epochs) = args.epochs {
        match args.phase {
            Phase::Teacher => config.teacher.set_epochs(epochs),
            Phase::Student => config.student.set_epochs(epochs),
        }
    }
    if args.phase == Phase::Teacher
        && let Some(flag) = [
            (args.temperature.is_some(), "--temperature"),
            (args.alpha.is_some(), "--alpha"),
            (args.init.is_some(), "--init"),
            (args.freeze.is_some(), "--freeze"),
            (args.score_out.is_some(), "--score-out"),
        ]
        .iter()
        .find_map(|(set, name)| set.then_some(*name))
    {
        bail!("{flag} only applies to `nanou train student`");
    }
    if let Some(t) = args.temperature {
        config.distill.temperature = t;
    }
    if let Some(a) = args.alpha {
        config.distill.alpha = a;
    }
    config.validate()?;
    if args.freeze.is_some() && args.init.is_none() {
        bail!("--freeze needs --init CKPT (the student whose encoder is kept)");
    }
    let init = args.init.as_deref().map(|checkpoint| StudentInit { checkpoint, freeze: args.freeze.unwrap_or(Freeze::None) });
    // Before --out is touched: a missing GPU or --teacher must not cost a moved-aside run.
    let teacher_ckpt = match (args.phase, &args.teacher) {
        (Phase::Student, None) => bail!("`nanou train student` needs --teacher CKPT (e.g. OUT_TEACHER/best.ckpt)"),
        (Phase::Student, Some(p)) => Some(p.clone()),
        (Phase::Teacher, Some(_)) => bail!("--teacher only applies to `nanou train student`"),
        (Phase::Teacher, None) => None,
    };
    let device = device(args.device)?;
    refuse_overlaps(&args)?;
    let lock = RunLock::acquire(&args.out)?;
    // Also before --force moves the old run aside: unreadable data leaves it in place.
    let opts = LoadOptions::default();
    let train = Dataset::open(&args.data, Split::Train, &opts).with_context(|| format!("loading {}", args.data.display()))?;
    let val = Dataset::open(&args.data, Split::Val, &opts).with_context(|| format!("loading {}", args.data.display()))?;
    // The run as this data runs it (the sample budget fixed into epochs): what it records.
    let config = config.fitted_to(train.samples().len());
    // What scoring needs is checked before training, not found missing after it.
    let test = match &args.score_out {
        Some(_) => Some(nanou_score::load_split(&args.data, Split::Test)?),
        None => None,
    };
    if args.carry_on && job_done(&args.out, args.score_out.as_deref())? {
        check_same_job(&args, &config, &train, &val)?;
        let what = args.score_out.as_ref().map_or(format!("{} holds a finished run", args.out.display()), |p| format!("{} exists", p.display()));
        return outln!("train {}: done already ({what}); nothing to run", format!("{:?}", args.phase).to_lowercase());
    }
    let (resume, force) = if args.carry_on {
        let flag = continue_flag(&args.out)?;
        (flag == Some("--resume"), flag == Some("--force"))
    } else {
        (args.resume, args.force)
    };
    // Hashed before --force moves the old run aside: an unreadable --teacher leaves it in place.
    let teacher_sha256 = teacher_ckpt.as_deref().map(nanou_data::manifest::sha256_file).transpose()?;
    let _lock = claim(lock, &args.out, resume, force)?;
    check_transfer_record(&args.out, init.as_ref(), resume)?;
    if let (Some(teacher), Some(sha256)) = (&teacher_ckpt, &teacher_sha256) {
        check_teacher_record(&args.out, teacher, sha256, resume)?;
    }

    let stop = stop::flag()?;
    let spec = RunSpec {
        config: &config,
        train: train.samples(),
        val: val.samples(),
        out_dir: &args.out,
        device,
        resume,
        stop: stop.clone(),
        data_root: args.data.display().to_string(),
    };
    let bar = progress_bar(match args.phase {
        Phase::Teacher => config.teacher.epochs,
        Phase::Student => config.student.epochs,
    });
    let mut on_event = |e: &Event| report(&bar, &stop, e);
    let summary = stop::while_training(|| match args.phase {
        Phase::Teacher => train_teacher(&spec, &mut on_event),
        Phase::Student => train_student_from(&spec, teacher_ckpt.as_deref().expect("checked above"), init.as_ref(), &mut on_event),
    })?;
    bar.finish_and_clear();
    write_curves(&args.out, args.phase)?;
    if let Some(err) = unfinished(&summary, "resume with --resume") {
        if summary.interrupted {
            let _ = print_summary(args.phase, &summary, args.json); // says "interrupted"
        }
        return Err(err);
    }
    print_summary(args.phase, &summary, args.json)?;
    match (&args.score_out, &test) {
        (Some(path), Some(test)) => score(&args.data, test, &config, &summary, path),
        _ => Ok(()),
    }
}

/// `--out` (and `--score-out`) must not be, contain or lie inside an input.
fn refuse_overlaps(args: &Args) -> anyhow::Result<()> {
    let mut inputs = vec![Role::new("--data", &args.data)];
    for (flag, path) in [("--config", &args.config), ("--teacher", &args.teacher), ("--init", &args.init)] {
        if let Some(p) = path {
            inputs.push(Role::new(flag, p));
        }
    }
    refuse_overlap(Role::new("--out", &args.out), &inputs)?;
    if let Some(score) = &args.score_out {
        if score.is_dir() {
            bail!("--score-out {} is a folder: give the score file's path", score.display());
        }
        refuse_overlap(Role::new("--score-out", score), &inputs)?;
        // In the run folder a score could replace a checkpoint, and would be a file no run
        // writes there to every later start.
        match refuse_overlap(Role::new("--score-out", score), &[Role::new("--out", &args.out)]) {
            Err(nanou_io::Error::Overlap { relation, .. }) => {
                bail!("--score-out {} {relation} the run folder --out {}: write the score beside the folder", score.display(), args.out.display())
            }
            r => r?,
        }
    }
    Ok(())
}

/// `--continue` found the job done: only if it is this job. A student's teacher must be the
/// one recorded; a score file must score this (T, α) on this `--data`, from the checkpoint in
/// `--out`; a finished run must be of this phase, data and config (what `--resume` checks).
fn check_same_job(args: &Args, config: &TrainConfig, train: &Dataset, val: &Dataset) -> anyhow::Result<()> {
    if let Some(teacher) = &args.teacher {
        refuse_other_teacher(&args.out, &nanou_data::manifest::sha256_file(teacher)?)?;
    }
    if let Some(score) = &args.score_out {
        let found = FoldResult::read(score).with_context(|| format!("--continue: {} exists but is not a score file; move it or choose another --score-out", score.display()))?;
        let point = nanou_train::cv::GridPoint::new(config.distill.temperature, config.distill.alpha)?.id();
        let data = path_from(score, &args.data)?;
        // From the folder, not the file: a job whose checkpoints were pruned after scoring is
        // still done.
        let checkpoint = path_from(score, &args.out).map(|dir| Path::new(&dir).join("best.ckpt").display().to_string()).unwrap_or_default();
        if (&found.point, &found.data, &found.checkpoint) != (&point, &data, &checkpoint) {
            bail!(
                "--continue: {} scores {} on {} from {}, not this job ({point} on {data} from {checkpoint}): move it or choose another --score-out",
                score.display(),
                found.point,
                found.data,
                found.checkpoint
            );
        }
        return Ok(());
    }
    let last = args.out.join("last.ckpt");
    let state = Checkpoint::load(&last)?.state;
    let kind = match args.phase {
        Phase::Teacher => ModelKind::Teacher,
        Phase::Student => ModelKind::Student,
    };
    if state.kind != kind {
        bail!("--continue: {} holds a finished {:?} run, not a {kind:?} one: choose another --out", args.out.display(), state.kind);
    }
    let hash = nanou_train::store::run_record::dataset_hash([train.samples(), val.samples()]);
    state
        .manifest
        .check_resume(config, &hash, &args.data.display().to_string())
        .map_err(|reason| anyhow::anyhow!("--continue: {} holds a finished run of other settings: {reason}", last.display()))
}

/// Checks what the locked `--out` holds: a fresh start needs a folder with no run in it (or
/// `--force`, which moves that run aside), `--resume` one with a run.
fn claim(lock: RunLock, out: &Path, resume: bool, force: bool) -> anyhow::Result<RunLock> {
    let what = match (run_contents(out)?, resume) {
        (RunContents::Resumable(_), true) | (RunContents::Nothing, false) => return Ok(lock),
        (RunContents::Nothing, true) => bail!("--resume: {} holds no run to continue (start one without --resume)", out.display()),
        (RunContents::Resumable(p), false) => format!("holds a training run ({}); pass --resume to continue it,", p.display()),
        (RunContents::Stranded(p), _) => format!("holds checkpoints ({}) but no last.ckpt to continue from; pass", p.display()),
        (RunContents::Foreign(p), _) => format!("holds files that training does not write ({}); pass", p.display()),
    };
    if resume {
        bail!("--resume: {} {what} --force to move them aside and start afresh", out.display());
    }
    if !force {
        bail!("{} {what} --force to move it to {}.old-<time> and start afresh, or choose another --out", out.display(), out.display());
    }
    let (lock, old) = lock.set_aside()?;
    errln!("moved the previous contents of {} to {}", out.display(), old.display())?;
    Ok(lock)
}

/// `OUT/teacher.json` records the sha256 of the checkpoint a student run distils from, so that
/// `--resume` and `--continue` cannot carry on with another teacher (a run from before the
/// record gets one).
fn check_teacher_record(out: &Path, teacher: &Path, sha256: &str, resume: bool) -> anyhow::Result<()> {
    let path = out.join(TEACHER_RECORD);
    if resume {
        refuse_other_teacher(out, sha256)?;
    }
    let record = serde_json::json!({ "teacher": teacher, "sha256": sha256 });
    nanou_io::write_atomic(&path, record.to_string().as_bytes())?;
    Ok(())
}

/// Fails if `OUT/teacher.json` names a teacher other than the one whose sha256 is `sha256`.
fn refuse_other_teacher(out: &Path, sha256: &str) -> anyhow::Result<()> {
    let path = out.join(TEACHER_RECORD);
    let Ok(bytes) = std::fs::read(&path) else { return Ok(()) };
    let before: serde_json::Value = serde_json::from_slice(&bytes).with_context(|| format!("reading {}", path.display()))?;
    if before["sha256"].as_str() != Some(sha256) {
        bail!(
            "{} distilled from another teacher ({}, sha256 {}): pass that --teacher, or --force to start afresh",
            out.display(),
            before["teacher"].as_str().unwrap_or("?"),
            before["sha256"].as_str().unwrap_or("?")
        );
    }
    Ok(())
}

/// The teacher record's name in a student's run folder.
const TEACHER_RECORD: &str = "teacher.json";

/// `OUT/transfer.json` records `--init`/`--freeze` of a transfer run, so that `--resume`
/// cannot silently continue it with a different (or no) frozen part.
fn check_transfer_record(out: &std::path::Path, init: Option<&StudentInit<'_>>, resume: bool) -> anyhow::Result<()> {
    let path = out.join("transfer.json");
    let now = init.map(|i| serde_json::json!({ "init": i.checkpoint, "freeze": i.freeze.name() }));
    if resume {
        let before: Option<serde_json::Value> = match std::fs::read(&path) {
            Ok(b) => Some(serde_json::from_slice(&b).with_context(|| format!("reading {}", path.display()))?),
            Err(_) => None,
        };
        if before != now {
            bail!(
                "--resume with different transfer options than the run in {}: it used {}, now {} (pass the same --init/--freeze)",
                out.display(),
                before.map_or("no --init".to_string(), |v| v.to_string()),
                now.map_or("no --init".to_string(), |v| v.to_string())
            );
        }
        return Ok(());
    }
    match now {
        Some(v) => {
            std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
            nanou_io::write_atomic(&path, v.to_string().as_bytes())?;
        }
        None if path.is_file() => std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?,
        None => {}
    }
    Ok(())
}

/// Scores the selected checkpoint on `data`'s test split (the QAT fake-quantized twin, which
/// equals the INT8 export) and writes a [`FoldResult`].
fn score(data: &Path, test: &Dataset, config: &TrainConfig, summary: &TrainSummary, path: &Path) -> anyhow::Result<()> {
    let o = nanou_score::evaluate(&summary.best_checkpoint, test.samples(), 0.5, false)?;
    let point = nanou_train::cv::GridPoint::new(config.distill.temperature, config.distill.alpha)?;
    let m = o.summary.metrics;
    let result = FoldResult {
        point: point.id(),
        temperature: point.temperature,
        alpha: point.alpha,
        data: path_from(path, data)?,
        images: o.images,
        f05: m.f05,
        miou: m.miou,
        metrics: m,
        best_epoch: summary.best_epoch,
        epochs: summary.epochs_done,
        checkpoint: path_from(path, &summary.best_checkpoint)?,
    };
    result.write(path)?;
    outln!("score on {}/test ({} images): F0.5 {:.4} mIoU {:.4} → {}", data.display(), o.images, m.f05, m.miou, path.display())
}

fn progress_bar(epochs: usize) -> ProgressBar {
    let bar = ProgressBar::new(epochs as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("epoch {pos}/{len} [{bar:30}] {msg} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

fn report(bar: &ProgressBar, stop: &AtomicBool, e: &Event) {
    match e {
        Event::Batch { batch, batches, loss, .. } => bar.set_message(format!("batch {}/{batches} loss {loss:.4}", batch + 1)),
        Event::Epoch(r) => {
            bar.set_position(r.epoch as u64 + 1);
            print_line(
                bar,
                stop,
                format!(
                    "epoch {:>3}  train_loss {:.4}  val_loss {:.4}  val_mIoU {:.4}  lr {:.1e}  {:.1}s",
                    r.epoch, r.train_loss, r.val_loss, r.val_miou, r.lr, r.seconds
                ),
            );
        }
        Event::Candidate { seed, index, count, epochs } => {
            bar.set_length(*epochs as u64);
            bar.set_position(0);
            print_line(bar, stop, format!("restart candidate {}/{count}: seed {seed}, {epochs} epochs", index + 1));
        }
        Event::Chosen { seed, metric, epochs } => {
            bar.set_length(*epochs as u64);
            print_line(bar, stop, format!("chosen: seed {seed} (best validation metric {metric:.4}); continuing to {epochs} epochs"));
        }
    }
}

/// A hidden bar drops println: off a TTY (logs, `nanou cv` jobs) print plainly; a closed
/// stderr stops the run after its checkpoint.
fn print_line(bar: &ProgressBar, stop: &AtomicBool, line: String) {
    if bar.is_hidden() {
        stop::progress(stop, format_args!("{line}"));
    } else {
        bar.println(line);
    }
}

fn write_curves(out: &std::path::Path, phase: Phase) -> anyhow::Result<()> {
    let csv = out.join("metrics.csv");
    if !csv.exists() {
        return Ok(()); // interrupted before the first epoch ended
    }
    let title = match phase {
        Phase::Teacher => "teacher (BU-Net)",
        Phase::Student => "student (Nano-U QAD)",
    };
    let curves = nanou_eval::plot::TrainingCurves::from_csv(&csv, title)?;
    let image = nanou_eval::plot::training_curves_png(&curves)?;
    Ok(nanou_io::write_atomic(&out.join("curves.png"), &image.png)?)
}

fn print_summary(phase: Phase, s: &TrainSummary, json: bool) -> anyhow::Result<()> {
    if json {
        let v = serde_json::json!({
            "phase": format!("{phase:?}").to_lowercase(),
            "epochs": s.epochs_done,
            "best_epoch": s.best_epoch,
            "best_metric": s.best_metric,
            "best_val_miou": s.best_val_miou,
            "early_stopped": s.early_stopped,
            "interrupted": s.interrupted,
            "last_checkpoint": s.last_checkpoint,
            "best_checkpoint": s.best_checkpoint,
        });
        return outln!("{v}");
    }
    let best = match (s.best_epoch, s.best_val_miou) {
        (Some(e), Some(m)) => format!("best epoch {e} val mIoU {m:.4}"),
        _ => "no finished epoch".into(),
    };
    let end = if s.interrupted {
        "interrupted (resume with --resume)"
    } else if s.early_stopped {
        "early-stopped"
    } else {
        "done"
    };
    outln!(
        "train {}: {end} after {} epochs, {best} → {}",
        format!("{phase:?}").to_lowercase(),
        s.epochs_done,
        s.best_checkpoint.display()
    )
}
