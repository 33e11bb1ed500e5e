//! `nanou cv --data DIR --out DIR --k 4 --temperatures 2 4 8 --alphas 0.3 0.5 0.7 [--jobs N]
//! [--plan [--format json|slurm]] [--rank-only]`: grouped K-fold cross-validation of the
//! distillation settings (T, α).
//!
//! The folds are made of whole sequences of the dataset's train and val splits (its test split
//! is never read) and written once as fold datasets under `OUT/folds` (`nanou_data::folds`).
//! One teacher is trained per fold and shared by every (T, α); each student job scores itself
//! on its fold and writes `OUT/results/<T_a>_fold<i>.json` last, atomically. A rerun skips
//! finished jobs and resumes unfinished training from `last.ckpt`, so killing `nanou cv` at any
//! point loses at most the epoch in progress. Every job is one `nanou train … --continue`
//! command, run here as a child process (`--jobs N` at a time) or, with `--plan`, printed as
//! JSON for any scheduler or written as Slurm job arrays under `OUT/slurm` (`--format slurm`,
//! whose last job ranks); `nanou cv … --rank-only` afterwards ranks the results.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use nanou_data::fold_datasets::{is_fold_set_of, list_frames, sequence_sizes, write_folds};
use nanou_data::folds::{DEFAULT_EARLY_STOP_FRACTION, Fold, grouped_k_fold};
use nanou_data::Split;
use nanou_train::cv::paths::{FOLDS_DIR, RUN_FILE};
use nanou_train::cv::{CvPaths, FoldResult, GridPoint, Job, RankedPoint, SlurmResources, plan_jobs, rank, ranking_table, slurm_scripts};
use nanou_io::{Role, RunLock, refuse_overlap, write_atomic};
use nanou_train::{continue_flag, job_done};

use crate::device::DeviceArg;
use crate::stop;

/// How the fold sets' `split.json` name their maker (its start: the arguments follow).
const GENERATOR: &str = "nanou cv ";

/// Arguments of `nanou cv`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Dataset root (canonical layout); only its train and val splits are used.
    #[arg(long)]
    pub data: PathBuf,
    /// Output folder (resumable: rerun with the same arguments to continue).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of folds.
    #[arg(long, default_value_t = 4)]
    pub k: usize,
    /// Distillation temperatures to try.
    #[arg(long, num_args = 1.., default_values_t = [2.0f32, 4.0, 8.0])]
    pub temperatures: Vec<f32>,
    /// Distillation weights α to try.
    #[arg(long, num_args = 1.., default_values_t = [0.3f32, 0.5, 0.7])]
    pub alphas: Vec<f32>,
    /// Jobs to run at once (separate processes).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Write out the job list (each job one `nanou train` command) instead of running it.
    #[arg(long)]
    pub plan: bool,
    /// With --plan: `json` prints the jobs; `slurm` writes sbatch job arrays and submit.sh
    /// under OUT/slurm (logs go to OUT/logs), ending with a ranking job.
    #[arg(long, value_enum, requires = "plan")]
    pub format: Option<PlanFormat>,
    /// With --format slurm: CPUs each training job asks for.
    #[arg(long)]
    pub cpus_per_task: Option<usize>,
    /// With --format slurm: memory each training job asks for, in Slurm's syntax (4G, 500M).
    #[arg(long)]
    pub mem: Option<String>,
    /// Rank the finished results without running any job (fails naming the missing ones):
    /// the last step after the jobs ran on a scheduler.
    #[arg(long, conflicts_with = "plan")]
    pub rank_only: bool,
    /// Training preset TOML passed to every job.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override both phases' epoch counts in every job.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Share of each fold's training frames held apart (whole sequences) for early stopping.
    #[arg(long, default_value_t = DEFAULT_EARLY_STOP_FRACTION)]
    pub early_stop_fraction: f64,
    /// Compute device of every job.
    #[arg(long, value_enum, default_value = "cpu")]
    pub device: DeviceArg,
}

/// How `--plan` writes the job list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlanFormat {
    /// JSON on stdout.
    Json,
    /// Slurm batch scripts under OUT/slurm.
    Slurm,
}

/// What `OUT/cv.json` records: a rerun must describe the same folds and training schedule,
/// or finished results of another setting would be mixed into the ranking.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunRecord {
    data: String,
    k: usize,
    early_stop_fraction: f64,
    /// sha256 of the `--config` file's bytes.
    config_sha256: Option<String>,
    /// `--epochs`.
    epochs: Option<usize>,
    folds: Vec<Fold>,
}

impl RunRecord {
    /// What differs from `now`, each as "what: recorded → now".
    fn differences(&self, now: &Self) -> String {
        let opt = |v: &Option<String>| v.clone().unwrap_or_else(|| "none".into());
        let epochs = |v: Option<usize>| v.map_or("the config's".into(), |e| e.to_string());
        let mut d = Vec::new();
        let mut differs = |what: &str, was: String, is: String| {
            if was != is {
                d.push(format!("{what}: {was} → {is}"));
            }
        };
        differs("--data", self.data.clone(), now.data.clone());
        differs("--k", self.k.to_string(), now.k.to_string());
        differs("--early-stop-fraction", self.early_stop_fraction.to_string(), now.early_stop_fraction.to_string());
        differs("--config sha256", opt(&self.config_sha256), opt(&now.config_sha256));
        differs("--epochs", epochs(self.epochs), epochs(now.epochs));
        if self.folds != now.folds && self.data == now.data && self.k == now.k && self.early_stop_fraction == now.early_stop_fraction {
            // Same fold arguments, other folds: the data's sequences changed since.
            d.push("the folds (the data's sequences changed since)".into());
        }
        d.join("; ")
    }
}

/// Runs the verb.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.jobs == 0 {
        bail!("--jobs must be ≥ 1");
    }
    let format = args.format.unwrap_or(PlanFormat::Json);
    if args.cpus_per_task == Some(0) {
        bail!("--cpus-per-task must be at least 1 (Slurm rejects 0 at submit time)");
    }
    if format != PlanFormat::Slurm && (args.cpus_per_task.is_some() || args.mem.is_some()) {
        bail!("--cpus-per-task and --mem only apply to --plan --format slurm");
    }
    let grid = GridPoint::grid(&args.temperatures, &args.alphas)?;
    let mut inputs = vec![Role::new("--data", &args.data)];
    if let Some(c) = &args.config {
        inputs.push(Role::new("--config", c));
    }
    refuse_overlap(Role::new("--out", &args.out), &inputs)?;
    crate::run_dir::refuse_foreign(&args.out, RUN_FILE, &[FOLDS_DIR], "cv")?;
    let folds = args.out.join(FOLDS_DIR);
    if folds.exists() && !args.out.join(RUN_FILE).exists() && !is_fold_set_of(&folds, GENERATOR) {
        // Only a start that died before recording cv.json leaves folds of its own to replace.
        bail!("{} was not made by `nanou cv` (it holds more than fold sets that cv wrote) and there is no {RUN_FILE}: choose a new or empty --out", folds.display());
    }
    if args.rank_only && !args.out.join(RUN_FILE).is_file() {
        // Ranking a folder no cv run has made would first create it and plan folds in it.
        bail!("--rank-only: {} holds no cv run (no {RUN_FILE}); run `nanou cv` without --rank-only first", args.out.display());
    }
    // Owned for the whole run; each job locks its own folder inside.
    let _lock = RunLock::acquire(&args.out)?;
    let out = std::fs::canonicalize(&args.out).with_context(|| format!("resolving {}", args.out.display()))?;
    let layout = CvPaths::new(&out);
    let record = ensure_folds(&args, &layout)?;
    let jobs = plan_jobs(&layout, args.k, &grid, &train_args(&args)?);
    match (args.plan, format) {
        (true, PlanFormat::Json) => {
            let json = serde_json::json!({
                "folds": record.folds,
                "jobs": jobs.iter().map(|j| j.to_json("nanou")).collect::<Vec<_>>(),
                "then": "rerun this `nanou cv` command without --plan, with --rank-only: it ranks the results",
            });
            return outln!("{}", serde_json::to_string_pretty(&json)?);
        }
        (true, PlanFormat::Slurm) => return write_slurm(&args, &layout, &record, &jobs),
        (false, _) => {}
    }
    let started = Instant::now();
    if !args.rank_only {
        // SIGTERM then stops the jobs gracefully (forwarded to each), not this process alone.
        stop::while_training(|| run_jobs(&jobs, args.jobs))?;
    }
    let ranked = rank_results(&layout, &grid, args.k)
        .with_context(|| if args.rank_only { "--rank-only ranks finished jobs only: rerun `nanou cv` without it to run the missing ones (or let the scheduler's array finish)" } else { "ranking" })?;
    let json = serde_json::to_vec_pretty(&serde_json::json!({ "k": args.k, "metric": "mean F0.5 over folds, tie-break mean mIoU", "ranking": ranked }))?;
    write_atomic(&layout.ranking(), &json)?;
    outln!("{}", ranking_table(&ranked).trim_end_matches('\n'))?;
    let best = &ranked[0];
    outln!(
        "cv done in {:.0} s: best T={} α={} (mean F0.5 {:.4}, mean mIoU {:.4}) over {} folds → {}",
        started.elapsed().as_secs_f64(),
        best.temperature,
        best.alpha,
        best.mean_f05,
        best.mean_miou,
        args.k,
        layout.ranking().display()
    )
}

/// Extra `nanou train` arguments shared by every job.
fn train_args(args: &Args) -> anyhow::Result<Vec<String>> {
    let mut v = Vec::new();
    if let Some(c) = &args.config {
        let abs = std::fs::canonicalize(c).with_context(|| format!("reading --config {}", c.display()))?;
        v.extend(["--config".to_string(), abs.display().to_string()]);
    }
    if let Some(e) = args.epochs {
        v.extend(["--epochs".to_string(), e.to_string()]);
    }
    if args.device == DeviceArg::Cuda {
        v.extend(["--device".to_string(), "cuda".to_string()]);
    }
    Ok(v)
}

/// Writes the Slurm script set under `OUT/slurm` and makes `OUT/logs` (Slurm does not create
/// the folder of a job's output file; the job fails without it).
fn write_slurm(args: &Args, layout: &CvPaths, record: &RunRecord, jobs: &[Job]) -> anyhow::Result<()> {
    let program = std::env::current_exe().context("locating the nanou executable")?;
    let resources = SlurmResources { cpus_per_task: args.cpus_per_task, mem: args.mem.clone(), gpu: args.device == DeviceArg::Cuda };
    let scripts = slurm_scripts(layout, jobs, &program, &resources, &rank_args(args, layout, record)?)?;
    for dir in [layout.slurm(), layout.logs()] {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    for s in &scripts {
        write_atomic(&layout.slurm().join(&s.name), s.text.as_bytes())?;
    }
    remove_stale_sbatch(&layout.slurm(), &scripts)?;
    let submit = layout.slurm().join("submit.sh");
    outln!(
        "wrote {} Slurm scripts for {} jobs to {}; submit with: bash {} (logs in {}; running it again reruns only unfinished jobs)",
        scripts.len(),
        jobs.len(),
        layout.slurm().display(),
        submit.display(),
        layout.logs().display()
    )
}

/// Removes the `.sbatch` scripts an earlier plan of this run wrote for grid points the new one
/// has not (`slurm/` is this run's own; submit.sh no longer names them, and left there they
/// read as part of the plan).
fn remove_stale_sbatch(dir: &Path, scripts: &[nanou_train::cv::Script]) -> anyhow::Result<()> {
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry.with_context(|| format!("reading {}", dir.display()))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if name.ends_with(".sbatch") && !scripts.iter().any(|s| s.name == name) {
            std::fs::remove_file(&path).with_context(|| format!("removing the stale {}", path.display()))?;
        }
    }
    Ok(())
}

/// The `nanou cv` arguments of the ranking job: this run, named by canonical paths, with
/// `--rank-only`.
fn rank_args(args: &Args, layout: &CvPaths, record: &RunRecord) -> anyhow::Result<Vec<String>> {
    let mut v: Vec<String> = vec!["cv".into(), "--data".into(), record.data.clone(), "--out".into(), layout.root.display().to_string()];
    v.extend(["--k".into(), args.k.to_string(), "--early-stop-fraction".into(), args.early_stop_fraction.to_string()]);
    v.push("--temperatures".into());
    v.extend(args.temperatures.iter().map(f32::to_string));
    v.push("--alphas".into());
    v.extend(args.alphas.iter().map(f32::to_string));
    v.extend(train_args(args)?);
    v.push("--rank-only".into());
    Ok(v)
}

/// Makes the fold datasets once; on a rerun checks that they describe the same split.
fn ensure_folds(args: &Args, layout: &CvPaths) -> anyhow::Result<RunRecord> {
    let data = std::fs::canonicalize(&args.data).with_context(|| format!("reading --data {}", args.data.display()))?;
    let frames = list_frames(&data, &[Split::Train, Split::Val]).with_context(|| format!("listing {}", data.display()))?;
    let folds = grouped_k_fold(&sequence_sizes(&frames), args.k, args.early_stop_fraction)?;
    let config_sha256 = match &args.config {
        Some(c) => Some(nanou_data::manifest::sha256_file(c).with_context(|| format!("reading --config {}", c.display()))?),
        None => None,
    };
    let record = RunRecord {
        data: data.display().to_string(),
        k: args.k,
        early_stop_fraction: args.early_stop_fraction,
        config_sha256,
        epochs: args.epochs,
        folds,
    };
    let run_file = layout.run_file();
    if run_file.is_file() {
        let bytes = std::fs::read(&run_file).with_context(|| format!("reading {}", run_file.display()))?;
        let before: RunRecord = serde_json::from_slice(&bytes).with_context(|| format!("reading {}", run_file.display()))?;
        if before != record {
            let what = if before.folds != record.folds || before.data != record.data {
                format!("other folds (data {}, k {}, early-stop fraction {})", before.data, before.k, before.early_stop_fraction)
            } else {
                "another training schedule".to_string()
            };
            bail!("{} holds a CV run over {what}: {}; use a new --out or the same arguments", layout.root.display(), before.differences(&record));
        }
        return Ok(record);
    }
    if layout.folds().exists() {
        // Folds without cv.json: an earlier start died before recording them (`run` refused
        // any other folder of that name).
        std::fs::remove_dir_all(layout.folds()).with_context(|| format!("removing {}", layout.folds().display()))?;
    }
    for f in &record.folds {
        errln!(
            "fold {}: scored {} | early stop {} | train {} sequences",
            f.index,
            f.scored.join(" "),
            f.early_stop.join(" "),
            f.train.len()
        )?;
    }
    write_folds(&layout.folds(), &data, &record.folds, &frames, &format!("{GENERATOR}--k {} from {}", args.k, data.display()))?;
    write_atomic(&run_file, &serde_json::to_vec_pretty(&record)?)?;
    Ok(record)
}

/// Whether a job's output says it is complete.
fn is_done(job: &Job) -> anyhow::Result<bool> {
    Ok(job_done(&job.out_dir, job.result.as_deref())?)
}

/// Jobs still to run: unfinished students, and teachers that an unfinished student needs.
fn pending(jobs: &[Job]) -> anyhow::Result<Vec<&Job>> {
    let mut todo: Vec<&Job> = Vec::new();
    for j in jobs.iter().filter(|j| j.result.is_some()) {
        if !is_done(j)? {
            todo.push(j);
        }
    }
    let needed: Vec<&String> = todo.iter().flat_map(|j| &j.depends_on).collect();
    let mut teachers = Vec::new();
    for t in jobs.iter().filter(|j| j.result.is_none() && needed.contains(&&j.id)) {
        if !is_done(t)? {
            teachers.push(t);
        }
    }
    teachers.extend(todo);
    Ok(teachers)
}

/// Copies a child's output to stderr, each line prefixed with the job id. If stderr closes,
/// cv stops starting jobs and drops the child's pipe, so the child checkpoints and stops too.
fn relay(id: String, stream: impl std::io::Read + Send + 'static, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines().map_while(Result::ok) {
            if errln!("[{id}] {line}").is_err() {
                stop::output_closed(&stop);
                return;
            }
        }
    })
}


fn spawn(job: &Job, stop: &Arc<AtomicBool>) -> anyhow::Result<(Child, Vec<std::thread::JoinHandle<()>>)> {
    let exe = std::env::current_exe().context("locating the nanou executable")?;
    let mut child = Command::new(exe)
        .args(&job.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting job {}", job.id))?;
    let mut relays = Vec::new();
    if let Some(o) = child.stdout.take() {
        relays.push(relay(job.id.clone(), o, stop.clone()));
    }
    if let Some(e) = child.stderr.take() {
        relays.push(relay(job.id.clone(), e, stop.clone()));
    }
    Ok((child, relays))
}

struct Running<'a> {
    job: &'a Job,
    child: Child,
    relays: Vec<std::thread::JoinHandle<()>>,
    started: Instant,
    /// A stop has been passed on to it ([`forward_stop`]).
    terminated: bool,
}

/// Passes a stop that this process received (SIGTERM or SIGINT) on to its running jobs as
/// SIGTERM, once each: a terminal's Ctrl-C reaches every job itself, but `kill [-INT] PID` or a
/// scheduler's cancel of this process would leave them training on with no one waiting for
/// them. SIGTERM, not SIGINT: a job that already had the terminal's Ctrl-C takes a second
/// SIGINT as "abort now", but a first SIGTERM as the same request to checkpoint and stop.
fn forward_stop(stop: &AtomicBool, running: &mut [Running]) {
    if !stop.load(Ordering::SeqCst) {
        return;
    }
    for r in running.iter_mut().filter(|r| !r.terminated) {
        r.terminated = true;
        #[cfg(unix)]
        if let Ok(pid) = libc::pid_t::try_from(r.child.id()) {
            // SAFETY: kill(2) on our own child's pid; it has not been reaped, so the pid is its.
            unsafe { libc::kill(pid, libc::SIGTERM) };
        }
    }
}

/// Runs the pending jobs, at most `parallel` at once, each after its dependencies.
fn run_jobs(jobs: &[Job], parallel: usize) -> anyhow::Result<()> {
    let todo = pending(jobs)?;
    let skipped = jobs.len() - todo.len();
    if skipped > 0 {
        errln!("{skipped} of {} jobs already done, skipped", jobs.len())?;
    }
    // Children get the same Ctrl-C (SIGTERM is forwarded) and checkpoint themselves; this
    // process stops starting jobs.
    let stop = stop::flag()?;
    let ids: Vec<&str> = todo.iter().map(|j| j.id.as_str()).collect();
    let mut state: BTreeMap<&str, &str> = BTreeMap::new(); // id → "done" | "failed"
    let mut queue: Vec<&Job> = todo.clone();
    let mut running: Vec<Running> = Vec::new();
    let total = todo.len();
    let mut failed = Vec::new();
    while !queue.is_empty() || !running.is_empty() {
        while running.len() < parallel && !stop.load(Ordering::SeqCst) {
            let ready = queue.iter().position(|j| {
                j.depends_on.iter().all(|d| !ids.contains(&d.as_str()) || state.get(d.as_str()) == Some(&"done"))
            });
            let Some(pos) = ready else { break };
            let job = queue.remove(pos);
            let resuming = continue_flag(&job.out_dir)? == Some("--resume");
            stop::progress(&stop, format_args!("[start {}/{total}] {}{}", total - queue.len(), job.id, if resuming { " (resuming)" } else { "" }));
            let (child, relays) = spawn(job, &stop)?;
            running.push(Running { job, child, relays, started: Instant::now(), terminated: false });
        }
        // Jobs whose dependency failed can never start.
        queue.retain(|j| {
            let blocked = j.depends_on.iter().any(|d| state.get(d.as_str()) == Some(&"failed"));
            if blocked {
                let why = if stop.load(Ordering::SeqCst) { "not started (stopped; a rerun resumes it)" } else { "a job it depends on failed" };
                stop::progress(&stop, format_args!("[skip] {}: {why}", j.id));
                failed.push(j.id.clone());
            }
            !blocked
        });
        if stop.load(Ordering::SeqCst) && running.is_empty() {
            break;
        }
        if running.is_empty() && !queue.is_empty() {
            bail!("jobs {:?} wait on dependencies that never run", queue.iter().map(|j| &j.id).collect::<Vec<_>>());
        }
        std::thread::sleep(Duration::from_millis(100));
        forward_stop(&stop, &mut running);
        let mut i = 0;
        while i < running.len() {
            match running[i].child.try_wait()? {
                None => i += 1,
                Some(status) => {
                    let r = running.remove(i);
                    for h in r.relays {
                        let _ = h.join();
                    }
                    let secs = r.started.elapsed().as_secs_f64();
                    if status.success() && is_done(r.job)? {
                        stop::progress(&stop, format_args!("[done] {} in {secs:.1} s", r.job.id));
                        state.insert(&r.job.id, "done");
                    } else if stop.load(Ordering::SeqCst) {
                        stop::progress(&stop, format_args!("[stopped] {} after {secs:.1} s ({status})", r.job.id));
                        state.insert(&r.job.id, "failed");
                    } else {
                        stop::progress(&stop, format_args!("[failed] {} after {secs:.1} s ({status})", r.job.id));
                        state.insert(&r.job.id, "failed");
                        failed.push(r.job.id.clone());
                    }
                }
            }
        }
    }
    if stop.load(Ordering::SeqCst) {
        return Err(stop::stopped("rerun the same `nanou cv` command to resume".into()));
    }
    if !failed.is_empty() {
        bail!("{} job(s) failed or were skipped: {}; fix the cause and rerun to resume", failed.len(), failed.join(", "));
    }
    Ok(())
}

/// Reads every (point, fold) result and ranks the points.
fn rank_results(layout: &CvPaths, grid: &[GridPoint], k: usize) -> anyhow::Result<Vec<RankedPoint>> {
    let mut scores: BTreeMap<(String, usize), (f64, f64)> = BTreeMap::new();
    for p in grid {
        for fold in 0..k {
            let path = layout.result(p, fold);
            if !path.is_file() {
                continue;
            }
            let r = FoldResult::read(&path)?;
            if r.point != p.id() {
                bail!("{} holds the result of {}, not {}", path.display(), r.point, p.id());
            }
            scores.insert((p.id(), fold), (r.f05, r.miou));
        }
    }
    Ok(rank(grid, k, |p, fold| scores.get(&(p.id(), fold)).copied())?)
}
