//! The fault suite of issue 13: every writing verb on a real full disk (a small tmpfs; needs
//! root, skipped with a note otherwise) and a kill loop of random SIGKILLs across `synth`,
//! `prepare`, `train`, `export` and `pipeline`. Afterwards no partial file sits under a final
//! name, failures exit non-zero, and rerunning gives the same bytes as an uninterrupted run.
#![cfg(unix)]

mod support;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use support::*;

/// A tmpfs mounted on a temporary folder, unmounted on drop.
struct SmallDisk {
    dir: tempfile::TempDir,
    filler: PathBuf,
}

impl SmallDisk {
    fn mount(size: &str) -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !mounted {
            eprintln!("note: full-disk checks skipped: cannot mount a tmpfs here (they need root)");
            return None;
        }
        let filler = dir.path().join("filler");
        Some(Self { dir, filler })
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Fills the disk, then frees `leave` bytes.
    fn fill(&self, leave: u64) {
        use std::io::Write;
        let mut f = std::fs::File::create(&self.filler).unwrap();
        let chunk = vec![0u8; 1 << 16];
        while f.write_all(&chunk).is_ok() {}
        let _ = f.flush();
        let len = f.metadata().unwrap().len();
        f.set_len(len.saturating_sub(leave)).unwrap();
    }

    fn free(&self) {
        let _ = std::fs::remove_file(&self.filler);
    }

    /// Entries other than the filler: what a failed command left on the disk.
    fn leftovers(&self, under: &Path) -> Vec<String> {
        let mut v: Vec<String> = snapshot(under).into_keys().filter(|k| k != "filler").collect();
        v.sort();
        v
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

/// Runs a command that must fail for lack of space; returns its stderr.
fn fails_for_space(args: &[&str]) -> String {
    let (_, se) = refused(args);
    assert!(se.contains("No space left on device"), "nanou {args:?}: {se}");
    se
}

#[test]
fn a_full_disk_leaves_no_partial_output_and_a_rerun_with_space_works() {
    let Some(disk) = SmallDisk::mount("4m") else { return };
    let t = trained();
    let d = disk.path();

    // synth: no half dataset (the old failure left one without split.json that reruns refused).
    let data = d.join("data");
    let synth = ["synth", "--out", s(&data), "--sequences", "7", "--frames", "8", "--no-jpeg"];
    disk.fill(64 << 10);
    fails_for_space(&synth);
    assert_eq!(disk.leftovers(d), Vec::<String>::new());
    disk.free();
    ok(&synth);
    assert_eq!(snapshot(&data), snapshot(&t.data), "the CLI and the library make the same bytes");

    // prepare (output on the small disk, source elsewhere).
    let src = t.root.join("prepare-src");
    if !src.exists() {
        std::fs::create_dir_all(&src).unwrap();
        for sub in ["img", "mask"] {
            copy_tree(&t.data.join("train").join(sub), &src.join(sub));
        }
    }
    let prep = d.join("prep");
    let prepare = ["prepare", "--format", "folder", "--src", s(&src), "--out", s(&prep)];
    disk.fill(32 << 10);
    fails_for_space(&prepare);
    assert!(!prep.exists() && disk.leftovers(d).iter().all(|k| k.starts_with("data")), "{:?}", disk.leftovers(d));
    disk.free();
    ok(&prepare);

    // export over an older model: the old bytes survive the failure.
    let model = d.join("model.tflite");
    let older = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/models/BotanicGarden.tflite")).unwrap();
    std::fs::write(&model, &older).unwrap();
    let export = ["export", "--checkpoint", s(&t.student), "--out", s(&model)];
    disk.fill(4 << 10);
    fails_for_space(&export);
    assert_eq!(std::fs::read(&model).unwrap(), older);
    disk.free();
    ok(&export);
    assert_eq!(std::fs::read(&model).unwrap(), std::fs::read(&t.model).unwrap());

    // run over an older .npy.
    let x = d.join("x.npy");
    nanou_engine::npy::NpyArray::from_i8(vec![1, 60, 80, 3], &vec![5i8; 60 * 80 * 3]).write(&x).unwrap();
    let y = d.join("y.npy");
    nanou_engine::npy::NpyArray::from_i8(vec![1, 2], &[7, 7]).write(&y).unwrap();
    let older = std::fs::read(&y).unwrap();
    let run = ["run", s(&t.model), "--input", s(&x), "--output", s(&y)];
    disk.fill(0);
    fails_for_space(&run);
    assert_eq!(std::fs::read(&y).unwrap(), older);
    disk.free();
    ok(&run);

    // predict: no 0-byte PNG.
    let pred = d.join("pred");
    std::fs::create_dir(&pred).unwrap();
    let img = t.data.join("test/img").read_dir().unwrap().next().unwrap().unwrap().path();
    let predict = ["predict", s(&t.model), s(&img), "--out", s(&pred)];
    disk.fill(0);
    fails_for_space(&predict);
    assert_eq!(snapshot(&pred).len(), 0);
    disk.free();
    ok(&predict);
    assert_eq!(snapshot(&pred).len(), 2);

    // train: a resumed run that cannot save keeps its last good checkpoint.
    let runs = d.join("run");
    let train = ["train", "teacher", "--data", s(&t.data), "--out", s(&runs), "--config", s(&t.config)];
    ok(&train);
    let before = snapshot(&runs);
    let resume = [&train[..], &["--resume", "--epochs", "3"]].concat();
    disk.fill(0);
    fails_for_space(&resume);
    assert_eq!(snapshot(&runs), before);
    disk.free();
    assert!(ok(&resume).contains("done after 3 epochs"));

    // pipeline: fails at its data stage without a half set; its rerun is the kill loop's.
    let pipe = d.join("pipe");
    disk.fill(64 << 10);
    let o = nanou(&["pipeline", "--out", s(&pipe), "--epochs", "1", "--sequences", "7", "--frames", "8", "--no-oracle"]);
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("No space left on device") && !se.contains("panicked"), "{se}");
    assert!(!pipe.join("data").exists());
    disk.free();
}

/// A deterministic pseudo-random sequence (xorshift64), so a failing schedule can be replayed.
struct Rng(u64);

impl Rng {
    fn below(&mut self, d: Duration) -> Duration {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        d.mul_f64((self.0 % 10_000) as f64 / 10_000.0)
    }
}

/// One command under the kill loop.
struct Subject<'a> {
    name: &'a str,
    /// Its output, removed before the reference and the loop.
    out: PathBuf,
    /// Arguments of the next attempt (a rerun may differ, e.g. `--resume`).
    args: &'a dyn Fn() -> Vec<String>,
    /// What must match an uninterrupted run.
    fingerprint: &'a dyn Fn() -> Vec<(String, String)>,
    /// After a kill: nothing partial may pass for done. Returns whether the output is complete
    /// (the kill landed after its final rename), which a rerun rightly refuses to overwrite.
    check: &'a dyn Fn(&[(String, String)]) -> bool,
    /// SIGKILLs to deal (attempts that finish first do not count), and the longest delay
    /// before one.
    kills: usize,
    max_delay: Duration,
}

fn run_to_end(args: &[String]) {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&a);
}

fn reset(out: &Path) {
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_file(out);
}

/// Runs `subj` once uninterrupted (the reference and its duration), then reruns it in place
/// under random SIGKILLs of its whole process group, checking after each attempt (one that
/// finished first must equal the reference; its output is then removed to go on killing),
/// and finally once to the end. Returns the SIGKILLs dealt.
fn kill_loop(subj: &Subject<'_>, rng: &mut Rng) -> usize {
    use std::os::unix::process::ExitStatusExt;
    reset(&subj.out);
    let started = Instant::now();
    run_to_end(&(subj.args)());
    let took = started.elapsed().min(subj.max_delay);
    let reference = (subj.fingerprint)();
    reset(&subj.out);
    let mut kills = 0;
    // A fast command (export: milliseconds) often finishes before its kill: allow retries.
    for k in 0..10 * subj.kills {
        if kills == subj.kills {
            break;
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_nanou"))
            .args((subj.args)())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .unwrap();
        let delay = rng.below(took);
        std::thread::sleep(delay);
        let _ = Command::new("kill").args(["-KILL", "--", &format!("-{}", child.id())]).status();
        let status = child.wait().unwrap();
        eprintln!("kill loop: {} attempt {k}, SIGKILL after {:.2} s: {status}", subj.name, delay.as_secs_f64());
        if status.signal() == Some(9) {
            kills += 1;
            if (subj.check)(&reference) {
                reset(&subj.out);
            }
        } else {
            assert!(status.success(), "{} attempt {k} failed: {status}", subj.name);
            assert_eq!((subj.fingerprint)(), reference, "{}: a run after kills differs from an uninterrupted one", subj.name);
            reset(&subj.out);
        }
    }
    run_to_end(&(subj.args)());
    assert_eq!((subj.fingerprint)(), reference, "{}: a killed and rerun command differs from an uninterrupted one", subj.name);
    kills
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Files under `root` with their sha256, as comparable pairs.
fn files(root: &Path) -> Vec<(String, String)> {
    snapshot(root).into_iter().collect()
}

/// What a run's checkpoints hold that an uninterrupted run reproduces: the position, the
/// metric history at full precision (without wall-clock seconds) and the predictions on
/// `data`'s val split (the confusion counts). Not the record bytes: burn stores random
/// parameter ids in them. A checkpoint that exists must load.
fn checkpoints(dir: &Path, data: &Path) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for name in ["last.ckpt", "best.ckpt"] {
        let p = dir.join(name);
        if !p.exists() {
            continue;
        }
        let c = nanou_train::Checkpoint::load(&p).unwrap_or_else(|e| panic!("{} does not load after a kill: {e}", p.display()));
        let history: Vec<String> =
            c.state.history.iter().map(|r| format!("{} {} {} {} {}", r.epoch, r.train_loss, r.val_loss, r.val_miou, r.lr)).collect();
        v.push((format!("{name} state"), format!("{:?} {} {history:?}", c.state.position, c.state.finished)));
        if c.state.finished || name == "best.ckpt" {
            let o = nanou(&["eval", "--model", s(&p), "--data", s(data), "--split", "val", "--json", "--no-oracle"]);
            assert!(o.status.success(), "eval {}: {}", p.display(), text(&o).1);
            let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            v.push((format!("{name} val confusion"), json["summary"]["confusion"].to_string()));
        }
    }
    v
}

/// A `.tflite`'s graph: tensors (with their data) and operators, not the metadata, whose run
/// manifest records the training's wall-clock start. An existing model must parse.
fn graph(model: &Path) -> Vec<(String, String)> {
    if !model.exists() {
        return Vec::new();
    }
    let mut g = nanou_tflite::read_file(model).unwrap_or_else(|e| panic!("{} does not parse after a kill: {e}", model.display()));
    g.metadata.clear();
    vec![("model graph".into(), sha256(format!("{:?}", (&g.tensors, &g.operators, &g.inputs, &g.outputs)).as_bytes()))]
}

/// An output that exists must be the complete reference output; returns whether it exists.
fn absent_or_equal(out: &Path, reference: &[(String, String)], what: &str) -> bool {
    let exists = out.exists();
    if exists {
        assert_eq!(files(out), reference, "a partial {what} sits under its final name {}", out.display());
    }
    exists
}

#[test]
fn kill_loop_reruns_match_uninterrupted_runs() {
    let t = trained();
    let tmp = tempfile::tempdir().unwrap();
    let mut rng = Rng(0x5eed_1337);
    let mut kills = 0;

    let data = tmp.path().join("data");
    let synth_args = strings(&["synth", "--out", s(&data), "--sequences", "7", "--frames", "8"]);
    kills += kill_loop(
        &Subject {
            name: "synth",
            out: data.clone(),
            args: &|| synth_args.clone(),
            fingerprint: &|| files(&data),
            check: &|r: &[(String, String)]| absent_or_equal(&data, r, "dataset"),
            kills: 5,
            max_delay: Duration::from_secs(20),
        },
        &mut rng,
    );

    let src = tmp.path().join("src");
    for sub in ["img", "mask"] {
        copy_tree(&t.data.join("train").join(sub), &src.join(sub));
    }
    let prep = tmp.path().join("prep");
    let prep_args = strings(&["prepare", "--format", "folder", "--src", s(&src), "--out", s(&prep)]);
    kills += kill_loop(
        &Subject {
            name: "prepare",
            out: prep.clone(),
            args: &|| prep_args.clone(),
            fingerprint: &|| files(&prep),
            check: &|r: &[(String, String)]| absent_or_equal(&prep, r, "prepared dataset"),
            kills: 4,
            max_delay: Duration::from_secs(20),
        },
        &mut rng,
    );

    let run = tmp.path().join("teacher");
    let train_args = || {
        let mut a = strings(&["train", "teacher", "--data", s(&t.data), "--out", s(&run), "--config", s(&t.config), "--epochs", "3"]);
        a.extend(nanou_train::continue_flag(&run).unwrap().map(String::from));
        a
    };
    kills += kill_loop(
        &Subject {
            name: "train",
            out: run.clone(),
            args: &train_args,
            fingerprint: &|| checkpoints(&run, &t.data),
            // A killed run folder is resumed, never refused.
            check: &|_: &[(String, String)]| {
                checkpoints(&run, &t.data);
                false
            },
            kills: 5,
            max_delay: Duration::from_secs(60),
        },
        &mut rng,
    );

    let model = tmp.path().join("model.tflite");
    let export_args = strings(&["export", "--checkpoint", s(&t.student), "--out", s(&model)]);
    kills += kill_loop(
        &Subject {
            name: "export",
            out: model.clone(),
            args: &|| export_args.clone(),
            fingerprint: &|| files(&model),
            check: &|r: &[(String, String)]| absent_or_equal(&model, r, "model"),
            kills: 3,
            max_delay: Duration::from_secs(20),
        },
        &mut rng,
    );

    let pipe = tmp.path().join("pipe");
    let pipe_args = strings(&["pipeline", "--out", s(&pipe), "--epochs", "1", "--sequences", "7", "--frames", "8", "--no-oracle"]);
    let pipe_fingerprint = || {
        let mut v = files(&pipe.join("data"));
        v.extend(checkpoints(&pipe.join("teacher"), &pipe.join("data")));
        v.extend(checkpoints(&pipe.join("student"), &pipe.join("data")));
        v.extend(graph(&pipe.join("model.tflite")));
        v
    };
    kills += kill_loop(
        &Subject {
            name: "pipeline",
            out: pipe.clone(),
            args: &|| pipe_args.clone(),
            fingerprint: &pipe_fingerprint,
            check: &|r: &[(String, String)]| {
                let data: Vec<_> = r.iter().filter(|(k, _)| !k.contains(' ')).cloned().collect();
                absent_or_equal(&pipe.join("data"), &data, "pipeline dataset");
                checkpoints(&pipe.join("teacher"), &pipe.join("data"));
                checkpoints(&pipe.join("student"), &pipe.join("data"));
                let m = pipe.join("model.tflite");
                if m.exists() {
                    assert_eq!(graph(&m), r.iter().filter(|(k, _)| k == "model graph").cloned().collect::<Vec<_>>(), "partial model.tflite");
                }
                false
            },
            kills: 4,
            max_delay: Duration::from_secs(25),
        },
        &mut rng,
    );
    assert!(kills >= 20, "{kills} kills");
}
