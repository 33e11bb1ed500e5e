//! Shared by the data-safety and fault-suite tests: running the real `nanou` binary, sha256
//! snapshots of folders, and a tiny dataset with a trained teacher, student and model built
//! once per test binary.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use sha2::{Digest, Sha256};

/// A training preset small enough for one-second epochs (teacher 1 epoch, student 2), shared
/// with the Slurm CI stage.
pub const CONFIG: &str = include_str!("../../../../tests/fixtures/tiny-train.toml");

pub fn nanou(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nanou")).args(args).output().expect("start nanou")
}

pub fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Runs a command that must succeed; returns stdout + stderr.
pub fn ok(args: &[&str]) -> String {
    let o = nanou(args);
    let (so, se) = text(&o);
    assert!(o.status.success(), "nanou {args:?} failed ({})\nstdout:\n{so}\nstderr:\n{se}", o.status);
    format!("{so}{se}")
}

/// Runs a command that must fail with exit status 1 and no panic; returns (stdout, stderr).
pub fn refused(args: &[&str]) -> (String, String) {
    let o = nanou(args);
    let (so, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "nanou {args:?} should fail with 1\nstdout:\n{so}\nstderr:\n{se}");
    assert!(!se.contains("panicked"), "{se}");
    (so, se)
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

pub fn sha256(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Relative path → sha256 of every file under `root` (or of `root` itself if it is a file);
/// folders map to "dir". The run-folder lock file is bookkeeping, not data: left out.
pub fn snapshot(root: &Path) -> BTreeMap<String, String> {
    fn walk(root: &Path, dir: &Path, into: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if rel.ends_with(nanou_io::LOCK_FILE) {
                continue;
            }
            if p.is_dir() {
                into.insert(rel, "dir".into());
                walk(root, &p, into);
            } else {
                into.insert(rel, sha256(&std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut m = BTreeMap::new();
    if root.is_file() {
        m.insert(String::new(), sha256(&std::fs::read(root).unwrap()));
    } else if root.is_dir() {
        walk(root, root, &mut m);
    }
    m
}

/// Snapshots of several paths at once.
pub fn snapshots(paths: &[&Path]) -> Vec<BTreeMap<String, String>> {
    paths.iter().map(|p| snapshot(p)).collect()
}

/// A synthetic dataset (7 sequences × 8 frames, no JPEG) at `dir`.
pub fn tiny_data(dir: &Path) {
    let cfg = nanou_data::synth::SynthConfig { sequences: 7, frames: 8, jpeg: false, ..Default::default() };
    nanou_data::synth::generate(dir, &cfg, &|| {}).unwrap();
}

/// A dataset, the tiny preset, a teacher and a student (one epoch each) and the student's
/// INT8 model, built once per test binary. Tests copy what they would modify.
pub struct Trained {
    pub root: PathBuf,
    pub data: PathBuf,
    pub config: PathBuf,
    pub teacher: PathBuf,
    pub student: PathBuf,
    pub model: PathBuf,
}

pub fn trained() -> &'static Trained {
    static T: OnceLock<Trained> = OnceLock::new();
    T.get_or_init(|| {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("nanou-safety-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        let data = root.join("data");
        tiny_data(&data);
        let config = root.join("tiny.toml");
        std::fs::write(&config, CONFIG).unwrap();
        let (t, st) = (root.join("teacher"), root.join("student"));
        ok(&["train", "teacher", "--data", s(&data), "--out", s(&t), "--config", s(&config)]);
        let teacher = t.join("best.ckpt");
        ok(&["train", "student", "--data", s(&data), "--out", s(&st), "--config", s(&config), "--teacher", s(&teacher), "--epochs", "1"]);
        let student = st.join("best.ckpt");
        let model = root.join("model.tflite");
        ok(&["export", "--checkpoint", s(&student), "--out", s(&model)]);
        Trained { root, data, config, teacher, student, model }
    })
}

/// A child killed on drop, so a failed assertion never leaves training running.
pub struct Running(pub Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Running {
    /// Waits for the child and collects its output.
    pub fn output(&mut self) -> Output {
        use std::io::Read;
        let (mut stdout, mut stderr) = (Vec::new(), Vec::new());
        if let Some(mut o) = self.0.stdout.take() {
            o.read_to_end(&mut stdout).unwrap();
        }
        if let Some(mut e) = self.0.stderr.take() {
            e.read_to_end(&mut stderr).unwrap();
        }
        Output { status: self.0.wait().unwrap(), stdout, stderr }
    }
}

/// Starts `nanou args` with its output piped (read it with [`Running::output`]).
pub fn start(args: &[&str]) -> Running {
    Running(Command::new(env!("CARGO_BIN_EXE_nanou")).args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap())
}

/// Waits (up to 5 minutes) until `cond` holds; panics if `child` exits first.
pub fn wait_for(child: &mut Running, what: &str, cond: impl Fn() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(300);
    while !cond() {
        if let Some(status) = child.0.try_wait().unwrap() {
            panic!("nanou exited ({status}) before {what}");
        }
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Sends `signal` (a `kill` name such as INT or KILL) to a process.
pub fn signal(pid: u32, signal: &str) {
    assert!(Command::new("kill").args([&format!("-{signal}"), &pid.to_string()]).status().unwrap().success());
}

/// Copies a folder tree.
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dst = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_tree(&p, &dst);
        } else {
            std::fs::copy(&p, &dst).unwrap();
        }
    }
}
