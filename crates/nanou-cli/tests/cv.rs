//! `nanou cv` on a tiny synthetic set (k = 2, two (T, α) points, one-epoch tiny models): the
//! folds on disk are sequence-disjoint, a run killed mid-way resumes without touching finished
//! results, a deleted result is the only job recomputed (to the same bytes), the ranking follows
//! the persisted scores, `--plan` lists `nanou train` commands and writes them as Slurm scripts
//! that rerun as no-ops, `--rank-only` ranks without training; and the transfer flags of
//! `nanou train student` (--init/--freeze) work and fail clearly.
#![cfg(unix)]

use std::collections::{BTreeMap, BTreeSet};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod support;

use support::CONFIG;

fn nanou(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nanou")).args(args).output().expect("start nanou")
}

fn ok(args: &[&str]) -> String {
    let out = nanou(args);
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "nanou {args:?} failed:\n{log}");
    log
}

fn fails(args: &[&str]) -> String {
    let out = nanou(args);
    assert!(!out.status.success(), "nanou {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Result file name → (bytes, modification time).
fn results(out: &Path) -> BTreeMap<String, (Vec<u8>, SystemTime)> {
    let Ok(dir) = std::fs::read_dir(out.join("results")) else { return BTreeMap::new() };
    dir.filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().ends_with(".json"))
        .map(|e| (e.file_name().to_string_lossy().into_owned(), (std::fs::read(e.path()).unwrap(), e.metadata().unwrap().modified().unwrap())))
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// Sequences of each split of a fold dataset's split.json.
fn fold_sequences(fold: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let m = json(&fold.join("split.json"));
    let mut by: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in m["files"].as_array().unwrap() {
        by.entry(f["split"].as_str().unwrap().into()).or_default().insert(f["sequence"].as_str().unwrap().into());
    }
    by
}

/// Runs `nanou cv` in its own process group and SIGKILLs the group once a first result exists.
fn run_and_kill_after_first_result(args: &[&str], out: &Path) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_nanou"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    while results(out).is_empty() && Instant::now() < deadline {
        if child.try_wait().unwrap().is_some() {
            panic!("nanou cv exited before any result was written");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let pgid = format!("-{}", child.id());
    let _ = Command::new("kill").args(["-KILL", "--", &pgid]).status();
    let _ = child.wait();
    // The jobs die a moment after cv: until they have, their run locks are still held and a
    // resumed cv would find them "in use".
    let gone = Instant::now() + Duration::from_secs(30);
    while group_alive(&pgid) && Instant::now() < gone {
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether any process of the group `-PGID` still exists.
fn group_alive(pgid: &str) -> bool {
    Command::new("kill").args(["-0", "--", pgid]).stderr(Stdio::null()).status().unwrap().success()
}

/// A scratch folder with a tiny synthetic dataset (6 sequences of 3 frames) and the tiny preset.
fn tiny_cv_inputs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let cfg = nanou_data::synth::SynthConfig { sequences: 6, frames: 3, jpeg: false, ..Default::default() };
    nanou_data::synth::generate(&data, &cfg, &|| {}).unwrap();
    let config = tmp.path().join("cv.toml");
    std::fs::write(&config, CONFIG).unwrap();
    (tmp, data, config)
}

#[test]
fn cv_resumes_after_a_kill_recomputes_only_missing_results_and_ranks_by_them() {
    let (tmp, data, config) = tiny_cv_inputs();
    let out: PathBuf = tmp.path().join("cv");
    let (d, o, c) = (data.to_str().unwrap(), out.to_str().unwrap(), config.to_str().unwrap());
    let args = ["cv", "--data", d, "--out", o, "--k", "2", "--temperatures", "2", "4", "--alphas", "0.5", "--jobs", "2", "--config", c];

    // The plan: two teachers first, then four students each after its fold's teacher.
    let plan: serde_json::Value = serde_json::from_str(&String::from_utf8(nanou(&[&args[..], &["--plan"]].concat()).stdout).unwrap()).unwrap();
    let jobs = plan["jobs"].as_array().unwrap();
    let ids: Vec<&str> = jobs.iter().map(|j| j["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["teacher_fold0", "teacher_fold1", "T2_a0.5_fold0", "T2_a0.5_fold1", "T4_a0.5_fold0", "T4_a0.5_fold1"]);
    for j in jobs {
        let cmd = j["command"].as_str().unwrap();
        assert!(cmd.starts_with(&format!("nanou train {} ", j["kind"].as_str().unwrap())), "{cmd}");
        if j["kind"] == "student" {
            assert_eq!(j["depends_on"][0].as_str().unwrap(), format!("teacher_fold{}", j["fold"]));
        }
    }

    // Folds on disk: sequence-disjoint scored folds covering train+val, early-stop ≠ scored,
    // and the source's test sequences nowhere.
    let source = json(&data.join("split.json"));
    let mut source_seqs: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in source["files"].as_array().unwrap() {
        source_seqs.entry(f["split"].as_str().unwrap().into()).or_default().insert(f["sequence"].as_str().unwrap().into());
    }
    let (f0, f1) = (fold_sequences(&out.join("folds/fold0")), fold_sequences(&out.join("folds/fold1")));
    assert!(f0["test"].is_disjoint(&f1["test"]));
    let scored: BTreeSet<String> = f0["test"].union(&f1["test"]).cloned().collect();
    let train_val: BTreeSet<String> = source_seqs["train"].union(&source_seqs["val"]).cloned().collect();
    assert_eq!(scored, train_val);
    for f in [&f0, &f1] {
        assert!(f["val"].is_disjoint(&f["test"]) && f["train"].is_disjoint(&f["test"]) && f["train"].is_disjoint(&f["val"]));
        for s in f.values() {
            assert!(s.is_disjoint(&source_seqs["test"]), "a test-split sequence entered a fold");
        }
    }

    // Kill mid-run, then resume: finished results are kept as they are.
    run_and_kill_after_first_result(&args, &out);
    let before_resume = results(&out);
    assert!(!before_resume.is_empty() && before_resume.len() < 4, "kill came too late: {:?}", before_resume.keys());
    let log = ok(&args);
    let all = results(&out);
    assert_eq!(all.len(), 4, "{log}");
    for (name, v) in &before_resume {
        assert_eq!(&all[name], v, "{name} was rewritten by the resumed run");
        let id = name.trim_end_matches(".json");
        assert!(!log.contains(&format!("] {id}")), "finished job {id} was started again:\n{log}");
    }

    // Delete one result: exactly that job runs again and rewrites the same bytes.
    let victim = "T4_a0.5_fold1.json";
    std::fs::remove_file(out.join("results").join(victim)).unwrap();
    let log = ok(&args);
    assert!(log.contains("5 of 6 jobs already done"), "{log}");
    assert_eq!(log.matches("[start ").count(), 1, "{log}");
    assert!(log.contains("[start 1/1] T4_a0.5_fold1"), "{log}");
    let again = results(&out);
    for (name, (bytes, mtime)) in &all {
        assert_eq!(&again[name].0, bytes, "{name} differs after recomputation");
        if name != victim {
            assert_eq!(&again[name].1, mtime, "{name} was rewritten");
        }
    }

    // The ranking follows the persisted scores: means recomputed from the result files.
    let ranking = json(&out.join("ranking.json"));
    let ranked = ranking["ranking"].as_array().unwrap();
    assert_eq!(ranked.len(), 2);
    let mut keys = Vec::new();
    for r in ranked {
        let point = r["point"].as_str().unwrap();
        let folds: Vec<serde_json::Value> = (0..2).map(|i| json(&out.join(format!("results/{point}_fold{i}.json")))).collect();
        let mean = |k: &str| folds.iter().map(|f| f[k].as_f64().unwrap()).sum::<f64>() / 2.0;
        assert!((r["mean_f05"].as_f64().unwrap() - mean("f05")).abs() < 1e-12, "{r}");
        assert!((r["mean_miou"].as_f64().unwrap() - mean("miou")).abs() < 1e-12, "{r}");
        keys.push((mean("f05"), mean("miou")));
    }
    assert!(keys[0].0 > keys[1].0 || (keys[0].0 == keys[1].0 && keys[0].1 >= keys[1].1), "not sorted by F0.5 then mIoU: {keys:?}");

    check_result_paths(&out);
    check_scheduler_plans(&args, &out, &ranking);

    // Decoder-only transfer through the CLI, and its errors.
    let fold1 = out.join("folds/fold1");
    let teacher = out.join("teachers/fold1/best.ckpt");
    let init = out.join("students/T2_a0.5/fold0/best.ckpt");
    let transfer = tmp.path().join("transfer");
    let (f, t, i, x) = (fold1.to_str().unwrap(), teacher.to_str().unwrap(), init.to_str().unwrap(), transfer.to_str().unwrap());
    let base = ["train", "student", "--data", f, "--teacher", t, "--config", c, "--epochs", "1", "--out", x];
    ok(&[&base[..], &["--init", i, "--freeze", "encoder"]].concat());
    assert_eq!(json(&transfer.join("transfer.json"))["freeze"], "encoder");
    let err = fails(&[&base[..], &["--resume"]].concat());
    assert!(err.contains("different transfer options"), "{err}");
    // A fresh --out: `transfer` holds a run, which a start without --resume is refused.
    let fresh = tmp.path().join("transfer-2");
    let fresh_base = [&base[..base.len() - 1], &[fresh.to_str().unwrap()]].concat();
    let err = fails(&[&fresh_base[..], &["--init", t, "--freeze", "encoder"]].concat());
    assert!(err.contains("--init") && err.contains("teacher"), "{err}");
    let err = fails(&[&base[..], &["--init", i, "--freeze", "decoder"]].concat());
    assert!(err.contains("decoder") && err.contains("encoder-and-bottleneck"), "{err}");
    let err = fails(&[&base[..], &["--freeze", "encoder"]].concat());
    assert!(err.contains("--freeze needs --init"), "{err}");

    // A rerun into the same folder with another schedule is refused, not mixed in.
    let err = fails(&[&args[..], &["--epochs", "3"]].concat());
    assert!(err.contains("another training schedule: --epochs: the config's → 3;"), "{err}");
}

/// Result files name their fold and checkpoint from their own folder, so that a run folder
/// elsewhere (a cluster's) writes the same bytes.
fn check_result_paths(out: &Path) {
    for (name, _) in results(out) {
        let r = json(&out.join("results").join(&name));
        let (point, fold) = name.trim_end_matches(".json").rsplit_once("_fold").unwrap();
        assert_eq!(r["data"], format!("../folds/fold{fold}"), "{name}");
        assert_eq!(r["checkpoint"], format!("../students/{point}/fold{fold}/best.ckpt"), "{name}");
    }
}

/// `--plan --format slurm` writes one array per kind of job whose tasks are the JSON plan's
/// commands; run by hand as Slurm would (task id in the environment), a finished job returns at
/// once and changes nothing. `--rank-only` writes the same ranking, and fails naming a missing
/// result instead of training it.
fn check_scheduler_plans(args: &[&str], out: &Path, ranking: &serde_json::Value) {
    let plan: serde_json::Value = serde_json::from_str(&ok(&[args, &["--plan"]].concat())).unwrap();
    let err = fails(&[args, &["--plan", "--cpus-per-task", "2"]].concat());
    assert!(err.contains("--cpus-per-task and --mem only apply to --plan --format slurm"), "{err}");
    let err = fails(&[args, &["--plan", "--format", "slurm", "--cpus-per-task", "0"]].concat());
    assert!(err.contains("--cpus-per-task must be at least 1"), "{err}");
    let said = ok(&[args, &["--plan", "--format", "slurm", "--cpus-per-task", "1", "--mem", "1G"]].concat());
    assert!(said.contains("submit.sh"), "{said}");
    assert!(out.join("logs").is_dir(), "Slurm needs the log folder to exist");
    let slurm = out.join("slurm");
    let mut files: Vec<String> = std::fs::read_dir(&slurm).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    files.sort();
    assert_eq!(files, ["rank.sbatch", "students-T2_a0.5.sbatch", "students-T4_a0.5.sbatch", "submit.sh", "teachers.sbatch"]);
    for j in plan["jobs"].as_array().unwrap() {
        let file = match j["kind"].as_str().unwrap() {
            "teacher" => "teachers.sbatch".to_string(),
            _ => format!("students-{}.sbatch", j["id"].as_str().unwrap().rsplit_once("_fold").unwrap().0),
        };
        let text = std::fs::read_to_string(slurm.join(&file)).unwrap();
        let args = j["command"].as_str().unwrap().strip_prefix("nanou ").unwrap();
        assert!(text.contains(&format!("{}) exec \"$nanou\" {args} ;;", j["fold"])), "{} missing from {file}:\n{text}", j["id"]);
        assert!(text.contains("#SBATCH --cpus-per-task=1\n#SBATCH --mem=1G\n"), "{text}");
    }
    let before = results(out);
    let task = Command::new("bash")
        .arg(slurm.join("students-T4_a0.5.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("NANOU", env!("CARGO_BIN_EXE_nanou"))
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&task.stdout);
    assert!(task.status.success() && log.contains("train student: done already"), "{log}{}", String::from_utf8_lossy(&task.stderr));
    assert_eq!(results(out), before, "a finished job's rerun rewrote a result");
    let rank = std::fs::read_to_string(slurm.join("rank.sbatch")).unwrap();
    assert!(rank.contains(" --rank-only\n") && !rank.contains("gres"), "{rank}");
    ok(&[args, &["--rank-only"]].concat());
    assert_eq!(&json(&out.join("ranking.json")), ranking);
    std::fs::rename(out.join("results/T2_a0.5_fold0.json"), out.join("aside.json")).unwrap();
    let err = fails(&[args, &["--rank-only"]].concat());
    assert!(err.contains("--rank-only") && err.contains("no result yet for T2_a0.5_fold0:"), "{err}");
    assert_eq!(results(out).len(), 3, "--rank-only ran a job");
    std::fs::rename(out.join("aside.json"), out.join("results/T2_a0.5_fold0.json")).unwrap();

    // A narrower plan removes the scripts of the grid points it dropped (submit.sh no longer
    // names them), and is refused nothing else.
    let t = args.iter().position(|a| *a == "--temperatures").unwrap();
    let narrower = [&args[..t + 2], &args[t + 3..]].concat();
    ok(&[&narrower[..], &["--plan", "--format", "slurm"]].concat());
    let mut files: Vec<String> = std::fs::read_dir(&slurm).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    files.sort();
    assert_eq!(files, ["rank.sbatch", "students-T2_a0.5.sbatch", "submit.sh", "teachers.sbatch"]);

    // Ranking a folder no cv run made fails without creating it.
    let fresh = out.with_file_name("never-ran");
    let o = args.iter().position(|a| *a == "--out").unwrap();
    let elsewhere = [&args[..o + 1], &[fresh.to_str().unwrap()], &args[o + 2..], &["--rank-only"]].concat();
    let err = fails(&elsewhere);
    assert!(err.contains("holds no cv run"), "{err}");
    assert!(!fresh.exists(), "--rank-only created {}", fresh.display());
}

/// A SIGTERM sent to `nanou cv` alone (`kill PID`, a scheduler cancelling it) reaches its jobs:
/// each checkpoints and stops, cv exits 143 once they have, and no job is left running.
#[test]
fn sigterm_to_cv_alone_stops_every_job_with_a_checkpoint() {
    stop_to_cv_alone_stops_every_job("-TERM", 143);
}

/// The same for a SIGINT sent to cv alone (`kill -INT PID`; a terminal's Ctrl-C reaches every
/// job anyway): cv passes it on, and exits 130.
#[test]
fn sigint_to_cv_alone_stops_every_job_with_a_checkpoint() {
    stop_to_cv_alone_stops_every_job("-INT", 130);
}

fn stop_to_cv_alone_stops_every_job(signal: &str, code: i32) {
    let (tmp, data, config) = tiny_cv_inputs();
    let out = tmp.path().join("cv");
    let (d, o, c) = (data.to_str().unwrap(), out.to_str().unwrap(), config.to_str().unwrap());
    let args = ["cv", "--data", d, "--out", o, "--k", "2", "--temperatures", "2", "--alphas", "0.5", "--jobs", "2", "--config", c, "--epochs", "500"];
    let mut cv = Command::new(env!("CARGO_BIN_EXE_nanou"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap();
    let group = format!("-{}", cv.id());
    let kill_group = || Command::new("kill").args(["-KILL", "--", &group]).status();
    let teachers = [out.join("teachers/fold0/last.ckpt"), out.join("teachers/fold1/last.ckpt")];
    let deadline = Instant::now() + Duration::from_secs(300);
    while !teachers.iter().all(|t| t.is_file()) {
        if Instant::now() > deadline || cv.try_wait().unwrap().is_some() {
            let _ = kill_group();
            panic!("the two teacher jobs did not both checkpoint");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = Command::new("kill").args([signal, &cv.id().to_string()]).status();
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = cv.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = kill_group();
            panic!("nanou cv did not stop within 120 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut log = String::new();
    std::io::Read::read_to_string(&mut cv.stderr.take().unwrap(), &mut log).unwrap();
    // Nothing of the group is left: `kill -0` finds no process.
    let alive = group_alive(&group);
    if alive {
        let _ = kill_group();
    }
    assert!(!alive, "jobs were left running after cv exited:\n{log}");
    assert_eq!(status.code(), Some(code), "{log}");
    for (fold, t) in teachers.iter().enumerate() {
        assert!(log.contains(&format!("[teacher_fold{fold}] terminated: saving a checkpoint")), "{log}");
        assert!(!nanou_train::Checkpoint::load(t).unwrap().state.finished, "{}", t.display());
    }
    assert!(log.contains("[stopped] teacher_fold0") && !log.contains("[start 3/"), "{log}");
}
