//! "Never lose a user's data" (issue 13), at the CLI: each case runs the real `nanou` binary
//! and checks the exit status, the message, and that the sha256 of every input and earlier
//! output is unchanged afterwards.
#![cfg(unix)]

mod support;

use std::path::Path;
use std::process::Stdio;

use support::*;

/// Case 2: a finished run is refused without --resume; --force moves it aside, intact.
#[test]
fn train_refuses_an_out_holding_a_run_unless_resume_or_force() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("teacher");
    copy_tree(t.teacher.parent().unwrap(), &out);
    let before = snapshot(&out);
    let args = ["train", "teacher", "--data", s(&t.data), "--out", s(&out), "--config", s(&t.config)];
    let (so, se) = refused(&args);
    assert!(se.contains("holds a training run") && se.contains("--resume") && se.contains("--force"), "{se}");
    assert!(!so.contains("done"), "{so}");
    assert_eq!(snapshot(&out), before, "a refused run changed the old one");
    // --force with a mistake it can see first (missing data, a student without --teacher)
    // leaves the old run where it is.
    let missing = tmp.path().join("no-such-data");
    let (_, se) = refused(&["train", "teacher", "--data", s(&missing), "--out", s(&out), "--config", s(&t.config), "--force"]);
    assert!(se.contains(&missing.display().to_string()), "{se}");
    let (_, se) = refused(&["train", "student", "--data", s(&t.data), "--out", s(&out), "--config", s(&t.config), "--force"]);
    assert!(se.contains("needs --teacher"), "{se}");
    assert_eq!(snapshot(&out), before, "a failed --force moved or changed the old run");
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 1, "a failed --force set the old run aside");

    let log = ok(&[&args[..], &["--force"]].concat());
    let old: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().path()).filter(|p| p != &out).collect();
    assert_eq!(old.len(), 1, "{old:?}");
    assert!(old[0].file_name().unwrap().to_str().unwrap().starts_with("teacher.old-"), "{old:?}");
    assert_eq!(snapshot(&old[0]), before, "--force must move the old run, not change it");
    assert!(log.contains(&format!("moved the previous contents of {}", out.display())), "{log}");
    assert!(out.join("best.ckpt").is_file());

    // A folder with files training never writes is not taken over either.
    let foreign = tmp.path().join("notes");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), b"years of work").unwrap();
    let (_, se) = refused(&["train", "teacher", "--data", s(&t.data), "--out", s(&foreign), "--config", s(&t.config)]);
    assert!(se.contains("holds files that training does not write") && se.contains("thesis.tex"), "{se}");
    assert_eq!(std::fs::read(foreign.join("thesis.tex")).unwrap(), b"years of work");
}

/// A pipeline or cv --out holding files that no run of theirs made (no pipeline.json / cv.json)
/// is refused before anything is written there, not even a lock file.
#[test]
fn pipeline_and_cv_refuse_an_out_holding_files_they_did_not_make() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let foreign = tmp.path().join("mine");
    std::fs::create_dir_all(foreign.join("teacher")).unwrap();
    std::fs::write(foreign.join("teacher/best.ckpt"), b"my checkpoint").unwrap();
    std::fs::write(foreign.join("ranking.json"), b"my ranking").unwrap();
    let before = snapshot(&foreign);
    let (so, se) = refused(&["pipeline", "--preset", "smoke", "--out", s(&foreign), "--no-oracle"]);
    assert!(se.contains("no `nanou pipeline` run made") && se.contains("pipeline.json"), "{se}");
    assert!(!so.contains("done"), "{so}");
    let (_, se) = refused(&["cv", "--data", s(&t.data), "--k", "2", "--out", s(&foreign), "--config", s(&t.config), "--epochs", "1"]);
    assert!(se.contains("no `nanou cv` run made") && se.contains("cv.json"), "{se}");
    assert_eq!(snapshot(&foreign), before, "a refused run wrote into the folder");
    assert!(!foreign.join(nanou_io::LOCK_FILE).exists(), "a refused run left its lock file");
    // A folder named like cv's own fold sets, holding the user's files, is not replaced.
    let folds = tmp.path().join("mine-folds");
    std::fs::create_dir_all(folds.join("folds/fold0")).unwrap();
    std::fs::write(folds.join("folds/fold0/split.csv"), b"my split").unwrap();
    let before = snapshot(&folds);
    let (_, se) = refused(&["cv", "--data", s(&t.data), "--k", "2", "--out", s(&folds), "--config", s(&t.config), "--epochs", "1"]);
    assert!(se.contains("was not made by `nanou cv`"), "{se}");
    assert_eq!(snapshot(&folds), before, "cv replaced a folds folder it did not make");
}

/// A temporary folder holding `src/{img,mask}`: the trained fixture's train frames in the
/// layout `prepare --format folder` reads.
fn folder_source() -> (tempfile::TempDir, std::path::PathBuf) {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("src");
    copy_tree(&t.data.join("train/img"), &src.join("img"));
    copy_tree(&t.data.join("train/mask"), &src.join("mask"));
    (tmp, src)
}

/// `prepare --force` does not move aside a folder that a running command holds (the run would
/// lose its folder mid-way); once the holder is gone it does.
#[test]
fn prepare_force_refuses_a_folder_a_run_holds() {
    let (tmp, src) = folder_source();
    let busy = tmp.path().join("busy");
    let lock = nanou_io::RunLock::acquire(&busy).unwrap();
    std::fs::write(busy.join("work.txt"), b"in progress").unwrap();
    let before = snapshot(&busy);
    let args = ["prepare", "--format", "folder", "--src", s(&src), "--out", s(&busy), "--force"];
    let (_, se) = refused(&args);
    assert!(se.contains(&format!("{} is in use by pid {}", busy.display(), std::process::id())), "{se}");
    assert_eq!(snapshot(&busy), before, "prepare --force touched a folder in use");
    drop(lock);
    ok(&args);
    let aside: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).filter(|n| n.starts_with("busy.old-")).collect();
    assert_eq!(aside.len(), 1, "{aside:?}");
    assert_eq!(std::fs::read(tmp.path().join(&aside[0]).join("work.txt")).unwrap(), b"in progress");
}

/// Case 3: `prepare --out SRC --force` (or inside SRC) is refused and SRC is untouched; a
/// real --force moves the old output aside.
#[test]
fn prepare_never_overwrites_its_source_and_force_keeps_the_old_output() {
    let (tmp, src) = folder_source();
    let before = snapshot(&src);
    for out in [src.clone(), src.join("img"), src.join("img/new"), tmp.path().to_path_buf()] {
        let (_, se) = refused(&["prepare", "--format", "folder", "--src", s(&src), "--out", s(&out), "--force"]);
        assert!(se.contains(&format!("--out {}", out.display())) && se.contains(&format!("--src {}", src.display())), "{se}");
        assert_eq!(snapshot(&src), before, "prepare --out {} --force changed the source", out.display());
    }

    let out = tmp.path().join("prepared");
    let args = ["prepare", "--format", "folder", "--src", s(&src), "--out", s(&out)];
    ok(&args);
    let first = snapshot(&out);
    let (_, se) = refused(&args);
    assert!(se.contains("exists and is not empty") && se.contains("--force"), "{se}");
    let log = ok(&[&args[..], &["--force"]].concat());
    let old = std::fs::read_dir(tmp.path()).unwrap().map(|e| e.unwrap().path()).find(|p| p.to_string_lossy().contains("prepared.old-"));
    let old = old.unwrap_or_else(|| panic!("no prepared.old-* after --force\n{log}"));
    assert_eq!(snapshot(&old), first);
    assert!(log.contains(&format!("kept as {}", old.display())), "{log}");
    assert_eq!(snapshot(&out), first, "prepare is deterministic");
    assert_eq!(snapshot(&src), before);
}

/// Case 4: an output that is an input is refused, naming both, and the input is untouched.
#[test]
fn outputs_that_are_inputs_are_refused() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("m.tflite");
    std::fs::copy(&t.model, &model).unwrap();
    let x = tmp.path().join("x.npy");
    nanou_engine::npy::NpyArray::from_i8(vec![1, 60, 80, 3], &vec![3i8; 60 * 80 * 3]).write(&x).unwrap();
    let png = tmp.path().join("a.png");
    std::fs::copy(t.data.join("test/img").read_dir().unwrap().next().unwrap().unwrap().path(), &png).unwrap();
    let ckpt = tmp.path().join("s.ckpt");
    std::fs::copy(&t.student, &ckpt).unwrap();
    let inputs: [&Path; 4] = [&model, &x, &png, &ckpt];
    let before = snapshots(&inputs);
    let dotted = tmp.path().join("sub/../s.ckpt");
    std::fs::create_dir(tmp.path().join("sub")).unwrap();
    let cases: [(Vec<&str>, &str, &Path); 5] = [
        (vec!["run", s(&model), "--input", s(&x), "--output", s(&model)], "MODEL", &model),
        (vec!["run", s(&model), "--input", s(&x), "--output", s(&x)], "--input", &x),
        (vec!["run", s(&model), "--image", s(&png), "--output", s(&png)], "--image", &png),
        (vec!["export", "--checkpoint", s(&ckpt), "--out", s(&ckpt)], "--checkpoint", &ckpt),
        (vec!["export", "--checkpoint", s(&ckpt), "--out", s(&dotted)], "--checkpoint", &ckpt),
    ];
    for (args, role, input) in &cases {
        let (_, se) = refused(args);
        assert!(se.contains("refusing to write") && se.contains(&format!("the input {role} {}", input.display())), "{args:?}: {se}");
        assert_eq!(snapshots(&inputs), before, "{args:?} changed an input");
    }
    // The same commands with a separate output work: the refusals are not blanket failures.
    ok(&["run", s(&model), "--input", s(&x), "--output", s(&tmp.path().join("y.npy"))]);
    ok(&["export", "--checkpoint", s(&ckpt), "--out", s(&tmp.path().join("e.tflite"))]);
    assert_eq!(snapshots(&inputs), before);
}

/// Case 5: while one `train` runs, a second on the same --out is told the first one's pid.
#[test]
fn a_second_train_on_a_busy_out_is_refused_with_the_holders_pid() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let args = ["train", "teacher", "--data", s(&t.data), "--out", s(&out), "--config", s(&t.config)];
    let mut first = start(&[&args[..], &["--epochs", "500"]].concat());
    let pid = first.0.id();
    let lock = out.join(nanou_io::LOCK_FILE);
    wait_for(&mut first, "the first run locked --out", || std::fs::read_to_string(&lock).is_ok_and(|s| s.trim() == pid.to_string()));
    for extra in [None, Some("--resume"), Some("--force")] {
        let second: Vec<&str> = args.iter().copied().chain(extra).collect();
        let (_, se) = refused(&second);
        assert!(se.contains(&format!("{} is in use by pid {pid}", out.display())), "{se}");
    }
    assert!(first.0.try_wait().unwrap().is_none(), "the first run must be unaffected");
    wait_for(&mut first, "a first checkpoint", || out.join("last.ckpt").is_file());
    signal(pid, "INT");
    assert_eq!(first.output().status.code(), Some(130));
    assert!(std::fs::read_dir(tmp.path()).unwrap().count() == 1, "no second run folder appeared");
}

/// Case 6: a closed stdout ends `inspect` quietly (no backtrace, status 141).
#[test]
fn a_closed_stdout_ends_inspect_quietly() {
    let t = trained();
    for json in [false, true] {
        let mut args = vec!["inspect", s(&t.model)];
        if json {
            args.push("--json");
        }
        // `| head` that has read enough: the read end is closed before nanou starts, so its
        // first write fails however fast it runs (closing it after the spawn raced the child).
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_nanou"))
            .args(&args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let (_, se) = text(&o);
        assert_eq!(o.status.code(), Some(141), "{se}");
        assert!(se.is_empty(), "a closed pipe is not an error to report: {se}");
    }
}

/// Case 6: training whose progress output closes (`2>&1 | head`) checkpoints and stops with
/// 141 instead of dying mid-epoch; --resume then finishes it.
#[test]
fn a_closed_pipe_stops_training_after_a_checkpoint() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let args = ["train", "teacher", "--data", s(&t.data), "--out", s(&out), "--config", s(&t.config), "--epochs", "3"];
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_nanou")).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    assert_eq!(child.wait().unwrap().code(), Some(141));
    let ckpt = nanou_train::Checkpoint::load(&out.join("last.ckpt")).expect("the checkpoint was saved before stopping");
    assert!(!ckpt.state.finished && ckpt.state.position.epoch < 3, "{:?}", ckpt.state.position);
    let log = ok(&[&args[..], &["--resume"]].concat());
    assert!(log.contains("done after 3 epochs"), "{log}");
}

/// Case 8: zero epochs produce no checkpoint, so nothing may say "done".
#[test]
fn zero_epochs_is_not_reported_as_done() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let zero = tmp.path().join("zero.toml");
    std::fs::write(&zero, CONFIG.replace("[teacher]\nepochs = 1", "[teacher]\nepochs = 0")).unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    for args in [
        vec!["train", "teacher", "--data", s(&t.data), "--out", s(&a), "--config", s(&t.config), "--epochs", "0"],
        vec!["train", "teacher", "--data", s(&t.data), "--out", s(&b), "--config", s(&zero)],
    ] {
        let o = nanou(&args);
        let (so, se) = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded:\n{so}{se}");
        assert!(!so.contains("done") && !se.contains("panicked"), "{so}{se}");
        assert!(se.contains("epoch"), "the message should say why: {se}");
    }
    assert!(!a.join("best.ckpt").exists() && !b.join("best.ckpt").exists());
}

/// Case 8: Ctrl-C saves a checkpoint and exits 130, so `train && export` stops.
#[test]
fn ctrl_c_saves_a_checkpoint_and_exits_130() {
    a_signal_saves_a_checkpoint_and_stops_the_chain("INT", 1, 130, "interrupt: saving a checkpoint");
}

/// Case 8: SIGTERM (`kill`, Slurm's `scancel` and time limit) does the same and exits 143.
#[test]
fn sigterm_saves_a_checkpoint_and_exits_143() {
    a_signal_saves_a_checkpoint_and_stops_the_chain("TERM", 1, 143, "terminated: saving a checkpoint");
}

/// Slurm signals every process of a job and `nanou cv` forwards its own SIGTERM, so a job can
/// get two at once: that is one request (checkpoint, then stop), not the abort of a second one.
#[test]
fn two_sigterms_at_once_still_save_a_checkpoint() {
    a_signal_saves_a_checkpoint_and_stops_the_chain("TERM", 2, 143, "terminated: saving a checkpoint");
}

/// Sends `sig` `times` times to a `train && touch` chain after its first checkpoint: the run
/// must save a loadable, unfinished checkpoint, say so, exit `code` and keep the chain from
/// going on.
fn a_signal_saves_a_checkpoint_and_stops_the_chain(sig: &str, times: usize, code: i32, notice: &str) {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let after = tmp.path().join("export-ran");
    let train = format!(
        "{} train teacher --data {} --out {} --config {} --epochs 500 && touch {}",
        env!("CARGO_BIN_EXE_nanou"),
        s(&t.data),
        s(&out),
        s(&t.config),
        s(&after)
    );
    let mut shell = Running(std::process::Command::new("sh").args(["-c", &train]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap());
    let lock = out.join(nanou_io::LOCK_FILE);
    wait_for(&mut shell, "a first checkpoint", || out.join("last.ckpt").is_file() && std::fs::read_to_string(&lock).is_ok_and(|s| !s.trim().is_empty()));
    let pid: u32 = std::fs::read_to_string(&lock).unwrap().trim().parse().unwrap();
    for _ in 0..times {
        signal(pid, sig);
    }
    let o = shell.output();
    let (so, se) = text(&o);
    assert_eq!(o.status.code(), Some(code), "SIG{sig}: {so}{se}");
    assert!(so.contains("interrupted") && !so.contains("done"), "{so}");
    assert!(se.contains(notice) && se.contains("interrupted: checkpoint saved in"), "{se}");
    assert!(!after.exists(), "the command after `&&` ran");
    let ckpt = nanou_train::Checkpoint::load(&out.join("last.ckpt")).unwrap();
    assert!(!ckpt.state.finished);
}

/// Predictions written into a dataset's `img/` (the images' own folder) would be read as
/// training images and break the image/mask pairing: refused before any work, as is `mask/`.
#[test]
fn predict_refuses_a_datasets_image_and_mask_folders() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    copy_tree(&t.data, &data);
    let before = snapshot(&data);
    let image = data.join("test/img").read_dir().unwrap().next().unwrap().unwrap().path();
    for folder in ["test/img", "test/mask"] {
        let out = data.join(folder);
        let (_, se) = refused(&["predict", s(&t.model), s(&image), "--out", s(&out)]);
        assert!(se.contains("image or mask folder") && se.contains(s(&out)), "{se}");
    }
    assert_eq!(snapshot(&data), before, "a refused predict wrote into the dataset");
    // Beside the splits is fine: the loader reads only img/ and mask/.
    ok(&["predict", s(&t.model), s(&image), "--out", s(&data.join("predictions"))]);
}

/// `export --out` and `run --output` replace only an older file of their own kind (a careless
/// path onto a dataset's `split.json` or an image is refused), and `train --score-out` may not
/// point into the run folder, where it could replace a checkpoint: refused before any work.
#[test]
fn outputs_replace_only_files_of_their_own_kind() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    copy_tree(&t.data, &data);
    let before = snapshot(&data);
    let split = data.join("split.json");
    let (_, se) = refused(&["export", "--checkpoint", s(&t.student), "--out", s(&split)]);
    assert!(se.contains("refusing to replace --out") && se.contains("not a .tflite model"), "{se}");
    let x = tmp.path().join("x.npy");
    nanou_engine::npy::NpyArray::from_i8(vec![1, 60, 80, 3], &vec![5i8; 60 * 80 * 3]).write(&x).unwrap();
    let image = data.join("test/img").read_dir().unwrap().next().unwrap().unwrap().path();
    let (_, se) = refused(&["run", s(&t.model), "--input", s(&x), "--output", s(&image)]);
    assert!(se.contains("refusing to replace --output") && se.contains("not a .npy array"), "{se}");
    assert_eq!(snapshot(&data), before, "a refused export or run changed the dataset");
    // Over an older file of their own kind both go ahead.
    let (model, y) = (tmp.path().join("m.tflite"), tmp.path().join("y.npy"));
    std::fs::copy(&t.model, &model).unwrap();
    std::fs::copy(&x, &y).unwrap();
    ok(&["export", "--checkpoint", s(&t.student), "--out", s(&model)]);
    ok(&["run", s(&t.model), "--input", s(&x), "--output", s(&y)]);
    let run = tmp.path().join("run");
    for (score, relation) in [(run.join("best.ckpt"), "lies inside"), (run.clone(), "is the same as")] {
        let args = ["train", "student", "--data", s(&t.data), "--out", s(&run), "--config", s(&t.config), "--teacher", s(&t.teacher), "--score-out", s(&score)];
        let (_, se) = refused(&args);
        assert!(se.contains(&format!("{relation} the run folder")), "{se}");
    }
    // What scoring needs is checked before any epoch: a folder as --score-out, or no test split.
    let (_, se) = refused(&["train", "student", "--data", s(&t.data), "--out", s(&run), "--config", s(&t.config), "--teacher", s(&t.teacher), "--score-out", s(tmp.path())]);
    assert!(se.contains("is a folder"), "{se}");
    std::fs::remove_dir_all(data.join("test")).unwrap();
    let score = tmp.path().join("score.json");
    let (_, se) = refused(&["train", "student", "--data", s(&data), "--out", s(&run), "--config", s(&t.config), "--teacher", s(&t.teacher), "--score-out", s(&score)]);
    assert!(se.contains("test"), "{se}");
    assert!(!run.exists() && !score.exists(), "a refused train made its --out or score");
}

/// `--continue` says "done already" only for this job: a finished teacher run is not a
/// student's, a student run goes on only with its own teacher, and a file at --score-out that
/// is not this job's score is refused, not taken as one.
#[test]
fn continue_takes_only_its_own_job_as_done() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    copy_tree(t.teacher.parent().unwrap(), &run);
    let student = ["train", "student", "--data", s(&t.data), "--out", s(&run), "--config", s(&t.config), "--teacher", s(&t.teacher), "--continue"];
    let (_, se) = refused(&student);
    assert!(se.contains("holds a finished Teacher run, not a Student one"), "{se}");
    let before = snapshot(&run);
    let log = ok(&["train", "teacher", "--data", s(&t.data), "--out", s(&run), "--config", s(&t.config), "--continue"]);
    assert!(log.contains("done already"), "{log}");
    assert_eq!(snapshot(&run), before, "a done job was trained again");
    // A student run goes on only with the teacher it distilled from (its sha256 is recorded).
    let st = tmp.path().join("student");
    copy_tree(t.student.parent().unwrap(), &st);
    let other = t.teacher.with_file_name("last.ckpt");
    assert_ne!(sha256(&std::fs::read(&other).unwrap()), sha256(&std::fs::read(&t.teacher).unwrap()));
    let before = snapshot(&st);
    for flag in ["--resume", "--continue"] {
        let args = ["train", "student", "--data", s(&t.data), "--out", s(&st), "--config", s(&t.config), "--teacher", s(&other), "--epochs", "2", flag];
        let (_, se) = refused(&args);
        assert!(se.contains("distilled from another teacher") && se.contains(s(&t.teacher)), "{flag}: {se}");
    }
    assert_eq!(snapshot(&st), before);
    let notes = tmp.path().join("notes.txt");
    std::fs::write(&notes, b"hi").unwrap();
    let fresh = tmp.path().join("fresh");
    let scored = ["train", "student", "--data", s(&t.data), "--out", s(&fresh), "--config", s(&t.config), "--teacher", s(&t.teacher), "--continue", "--score-out", s(&notes)];
    let (_, se) = refused(&scored);
    assert!(se.contains("is not a score file"), "{se}");
    assert_eq!(std::fs::read(&notes).unwrap(), b"hi");
    assert!(!fresh.exists(), "a refused train left its --out");
    // A scored job is done for the same point, also once its checkpoints are pruned; another
    // point or teacher is not this job.
    let (scored_run, score) = (tmp.path().join("scored"), tmp.path().join("score.json"));
    let job = |alpha: &str, teacher: &Path| -> Vec<String> {
        let args = ["train", "student", "--data", s(&t.data), "--out", s(&scored_run), "--config", s(&t.config), "--teacher", s(teacher), "--epochs", "1", "--alpha", alpha, "--score-out", s(&score), "--continue"];
        args.iter().map(|a| a.to_string()).collect()
    };
    let run_job = |alpha: &str, teacher: &Path| ok(&job(alpha, teacher).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(run_job("0.5", &t.teacher).contains("score on"));
    std::fs::remove_file(scored_run.join("best.ckpt")).unwrap();
    assert!(run_job("0.5", &t.teacher).contains("done already"));
    let (_, se) = refused(&job("0.25", &t.teacher).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(se.contains("not this job"), "{se}");
    let (_, se) = refused(&job("0.5", &other).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(se.contains("distilled from another teacher"), "{se}");
}

/// Case 8: two images with one stem would write the same files: refused before any work.
#[test]
fn predict_refuses_two_images_with_one_stem() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    std::fs::create_dir_all(&a).unwrap();
    std::fs::create_dir_all(&b).unwrap();
    let mut imgs = t.data.join("test/img").read_dir().unwrap().map(|e| e.unwrap().path());
    let (x, y) = (a.join("frame.png"), b.join("frame.png"));
    std::fs::copy(imgs.next().unwrap(), &x).unwrap();
    std::fs::copy(imgs.next().unwrap(), &y).unwrap();
    let out = tmp.path().join("pred");
    let (_, se) = refused(&["predict", s(&t.model), s(&x), s(&y), "--out", s(&out)]);
    assert!(se.contains(s(&x)) && se.contains(s(&y)) && se.contains("same stem"), "{se}");
    assert!(!out.join("frame.mask.png").exists());
    // An output file that is an image is refused too (`--out` holding the images is fine).
    let masked = a.join("x.mask.png");
    std::fs::copy(&x, &masked).unwrap();
    let before = snapshot(&masked);
    let x2 = a.join("x.png");
    std::fs::copy(&x, &x2).unwrap();
    let (_, se) = refused(&["predict", s(&t.model), s(&x2), s(&masked), "--out", s(&a)]);
    assert!(se.contains("refusing to write"), "{se}");
    assert_eq!(snapshot(&masked), before);
    let log = ok(&["predict", s(&t.model), s(&x), "--out", s(&a)]);
    assert!(log.contains("predicted 1 image(s)"), "{log}");
    // A second run onto those outputs is refused before any work, naming one; --force replaces.
    let before = snapshot(&a);
    let (_, se) = refused(&["predict", s(&t.model), s(&x), "--out", s(&a)]);
    assert!(se.contains("frame.mask.png") && se.contains("--force"), "{se}");
    assert_eq!(snapshot(&a), before, "a refused predict changed its old outputs");
    ok(&["predict", s(&t.model), s(&x), "--out", s(&a), "--force"]);
}
