//! Bad input at the CLI (issue 13, part B): a diverging learning rate, damaged checkpoints,
//! `--resume` with other data or settings, out-of-range config values, flags that would size
//! an allocation, truncated or mislabelled images, malformed `.npy` headers. Every case checks
//! the exit code, the message, and that the sha256 of every input and earlier output is the same
//! afterwards.

mod support;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use support::{nanou, ok, s, snapshot, snapshots, text, CONFIG};

/// Runs a command that must fail with exit code `code` (1: an error; 2: a refused flag) and
/// returns its stderr. Never a panic (101) or an abort (134).
fn fails(code: i32, args: &[&str]) -> String {
    let out = nanou(args);
    let (so, se) = text(&out);
    assert_eq!(out.status.code(), Some(code), "nanou {args:?}:\n{so}{se}");
    se
}

fn synth(out: &Path, seed: u64) {
    let cfg = nanou_data::synth::SynthConfig { sequences: 6, frames: 3, jpeg: false, seed, ..Default::default() };
    nanou_data::synth::generate(out, &cfg, &|| {}).unwrap();
}

fn write_config(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("{CONFIG}{extra}")).unwrap();
    p
}

fn png_bytes(w: u32, h: u32, grey: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let img: image::DynamicImage = if grey {
        image::GrayImage::from_fn(w, h, |_, y| image::Luma([if y >= h / 2 { 255 } else { 0 }])).into()
    } else {
        image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8 * 3, y as u8 * 3, 90])).into()
    };
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

fn jpeg_bytes(w: u32, h: u32) -> Vec<u8> {
    let mut out = Vec::new();
    image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8 * 3, y as u8 * 3, 90]))
        .write_to(&mut Cursor::new(&mut out), image::ImageFormat::Jpeg)
        .unwrap();
    out
}

/// The reference model: 1×60×80×3 int8 in, 1×60×80×1 int8 out.
fn model() -> PathBuf {
    nanou_testkit::model_path("TinyAgri")
}

/// Case 1: `lr = 1e6` and `lr = 1e30` (the issue's) diverge in epoch 0. Where a run diverges is
/// chaotic, so more runs ramp large rates up over a long warm-up (a ramp may also stay finite).
/// The run exits non-zero naming the epoch and
/// either the last loadable checkpoint or that none was written; every checkpoint left in OUT
/// loads (`eval --model`), holds finite epochs only, and the named one resumes (and diverges
/// again at the same epoch, leaving it as it was). At least one run must diverge after a
/// saved epoch.
#[test]
fn a_diverging_learning_rate_stops_and_leaves_only_loadable_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, 1);
    let mut named = 0;
    let ramps = [("4", 10), ("5", 10), ("6", 10), ("8", 10), ("8", 20), ("10", 20), ("15", 20), ("20", 40)];
    for (lr, warmup) in [("1e6", 1), ("1e30", 1)].into_iter().chain(ramps) {
        let config = write_config(dir.path(), &format!("lr{lr}-{warmup}.toml"), &format!("[schedule]\nwarmup_epochs = {warmup}\n"));
        let toml = std::fs::read_to_string(&config).unwrap().replace("lr = 5e-3\n[student]", &format!("lr = {lr}\n[student]"));
        std::fs::write(&config, toml).unwrap();
        let out = dir.path().join(format!("run{lr}-{warmup}"));
        let before = snapshots(&[&data, &config]);
        let run = nanou(&["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config), "--epochs", "8"]);
        assert_eq!(snapshots(&[&data, &config]), before, "lr {lr}: inputs changed");
        let (log, err) = text(&run);
        if run.status.success() && warmup > 1 {
            continue; // this ramp stayed finite on this machine
        }
        assert_eq!(run.status.code(), Some(1), "lr {lr}: {log}{err}");
        assert!(err.contains("diverged at epoch"), "lr {lr}: {err}");
        let last = out.join("last.ckpt");
        if err.contains("no checkpoint") {
            assert!(!last.exists() && !out.join("best.ckpt").exists(), "lr {lr}: {err}");
            continue;
        }
        assert!(err.contains(s(&last)), "lr {lr}: names no checkpoint: {err}");
        for ckpt in [&last, &out.join("best.ckpt")] {
            let outputs = snapshot(&out);
            ok(&["eval", "--model", s(ckpt), "--data", s(&data), "--split", "val", "--no-oracle"]);
            let state = nanou_train::Checkpoint::load(ckpt).unwrap().state;
            assert!(state.history.iter().all(|r| r.val_loss.is_finite() && r.val_miou.is_finite()), "lr {lr}");
            assert_eq!(snapshot(&out), outputs);
        }
        let outputs = snapshot(&out);
        let again = fails(1, &["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config), "--epochs", "8", "--resume"]);
        let epoch = |e: &str| e.split("diverged at epoch ").nth(1).and_then(|r| r.split(':').next()).map(str::to_string);
        assert_eq!(epoch(&again), epoch(&err), "lr {lr}: {again}");
        assert!(again.contains(s(&last)), "lr {lr}: {again}");
        assert_eq!(snapshot(&out), outputs, "lr {lr}: a diverging resume changed the run");
        named += 1;
    }
    assert!(named > 0, "no learning rate left a checkpoint before diverging: pick one that diverges after epoch 0");
}

/// Case 10: one flipped byte in a checkpoint's payload is refused as a checksum mismatch by
/// every verb that reads checkpoints, naming the file; nothing is written or changed.
#[test]
fn a_flipped_checkpoint_byte_is_refused_by_every_verb() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, 2);
    let config = write_config(dir.path(), "c.toml", "");
    let out = dir.path().join("teacher");
    ok(&["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config)]);
    for name in ["best.ckpt", "last.ckpt"] {
        let p = out.join(name);
        let mut bytes = std::fs::read(&p).unwrap();
        let at = bytes.len() / 2;
        bytes[at] ^= 0x01;
        std::fs::write(&p, bytes).unwrap();
    }
    let before = snapshots(&[&data, &config, &out]);
    let best = out.join("best.ckpt");
    let student = dir.path().join("student");
    for args in [
        vec!["eval", "--model", s(&best), "--data", s(&data), "--split", "val", "--no-oracle"],
        vec!["train", "student", "--data", s(&data), "--out", s(&student), "--config", s(&config), "--teacher", s(&best)],
        vec!["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config), "--resume", "--epochs", "2"],
        vec!["export", "--checkpoint", s(&best), "--out", s(&dir.path().join("m.tflite"))],
    ] {
        let err = fails(1, &args);
        assert!(err.contains("checksum mismatch") && err.contains(".ckpt"), "{args:?}: {err}");
    }
    assert_eq!(snapshots(&[&data, &config, &out]), before);
    assert!(!dir.path().join("m.tflite").exists());
}

/// Case 10: `--resume` with other data, or with other settings than the epoch limit, is
/// refused naming what differs; the run's files stay as they were. A larger `--epochs` resumes.
#[test]
fn resume_refuses_other_data_and_settings_but_extends_the_epochs() {
    let dir = tempfile::tempdir().unwrap();
    let (data, other) = (dir.path().join("data"), dir.path().join("other"));
    synth(&data, 3);
    synth(&other, 4);
    let config = write_config(dir.path(), "c.toml", "");
    let changed = write_config(dir.path(), "changed.toml", "hflip = 0.25\n");
    let out = dir.path().join("run");
    let train = |data: &Path, config: &Path, epochs: &str| {
        vec!["train".to_string(), "teacher".into(), "--data".into(), s(data).into(), "--out".into(), s(&out).into(), "--config".into(), s(config).into(), "--resume".into(), "--epochs".into(), epochs.into()]
    };
    ok(&["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config)]);
    let before = snapshots(&[&data, &other, &config, &changed, &out]);
    let args = train(&other, &config, "2");
    let err = fails(1, &args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(err.contains("other data") && err.contains(s(&other)), "{err}");
    let args = train(&data, &changed, "2");
    let err = fails(1, &args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(err.contains("augment.hflip 0.5 → 0.25"), "{err}");
    assert_eq!(snapshots(&[&data, &other, &config, &changed, &out]), before);
    let args = train(&data, &config, "2");
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(nanou_train::Checkpoint::load(&out.join("last.ckpt")).unwrap().state.history.len(), 2);
}

/// Case 10: out-of-range config values are refused before anything is written, naming the field.
#[test]
fn out_of_range_config_values_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    synth(&data, 5);
    for (extra, field) in [
        ("hflip = 2.0\n", "augment.hflip"),
        ("hue = nan\n", "augment.hue"),
        ("[plateau]\nmin_lr = -1.0\n", "plateau.min_lr"),
    ] {
        let config = write_config(dir.path(), "bad.toml", extra);
        let out = dir.path().join("never");
        let before = snapshots(&[&data, &config]);
        let err = fails(1, &["train", "teacher", "--data", s(&data), "--out", s(&out), "--config", s(&config)]);
        assert!(err.contains(field), "{field}: {err}");
        assert!(!out.exists(), "{field}");
        assert_eq!(snapshots(&[&data, &config]), before);
    }
    let config = write_config(dir.path(), "ok.toml", "");
    let err = fails(1, &["train", "teacher", "--data", s(&data), "--out", s(&dir.path().join("never")), "--config", s(&config), "--epochs", "0"]);
    assert!(err.contains("teacher.epochs"), "{err}");
}

/// Case 9: flags that size an allocation are checked against their limit first: an error
/// naming the flag and the limit, not an abort (exit 134).
#[test]
fn allocation_sized_flags_are_refused_with_their_limit() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(src.join("img")).unwrap();
    std::fs::create_dir_all(src.join("mask")).unwrap();
    std::fs::write(src.join("img/a.png"), png_bytes(8, 6, false)).unwrap();
    std::fs::write(src.join("mask/a.png"), png_bytes(8, 6, true)).unwrap();
    let before = snapshots(&[&src]);
    let out = dir.path().join("out");
    let err = fails(2, &["prepare", "--format", "folder", "--src", s(&src), "--out", s(&out), "--size", "99999x99999"]);
    assert!(err.contains("--size") && err.contains("16384"), "{err}");
    for (sequences, frames, flag, limit) in [
        ("4000000000", "10", "--sequences", "100000"),
        ("10", "4000000000", "--frames", "100000"),
        ("2000", "1000", "--sequences × --frames", "1000000"),
    ] {
        let err = fails(1, &["synth", "--out", s(&out), "--sequences", sequences, "--frames", frames]);
        assert!(err.contains(flag) && err.contains(limit), "{sequences} × {frames}: {err}");
    }
    assert!(!out.exists());
    assert_eq!(snapshots(&[&src]), before);
}

/// Case 8: `prepare` decodes every file it accepts: a truncated PNG is refused by name, for
/// the image and for the mask, and no output appears.
/// `eval` and `predict` tell a .tflite from a checkpoint by its content (the TFL3 identifier),
/// so a model named `M.TFLITE` or `model.bin` is not read as a corrupt checkpoint.
#[test]
fn a_model_is_known_by_its_content_not_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    support::tiny_data(&data);
    let want = ok(&["eval", "--model", s(&model()), "--data", s(&data), "--no-oracle", "--json"]);
    for name in ["M.TFLITE", "model.bin"] {
        let renamed = dir.path().join(name);
        std::fs::copy(model(), &renamed).unwrap();
        let got = ok(&["eval", "--model", s(&renamed), "--data", s(&data), "--no-oracle", "--json"]);
        assert_eq!(got.replace(s(&renamed), "M"), want.replace(s(&model()), "M"), "{name}");
        let img = std::fs::read_dir(data.join("test/img")).unwrap().next().unwrap().unwrap().path();
        ok(&["predict", s(&renamed), s(&img), "--out", s(&dir.path().join(format!("pred-{name}")))]);
    }
}

/// An error whose message quotes its cause says it once, not once per layer of the chain.
#[test]
fn an_error_says_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.tflite");
    std::fs::write(&empty, b"").unwrap();
    let err = fails(1, &["inspect", s(&empty)]);
    assert_eq!(err.matches("too short").count(), 1, "{err}");
    let err = fails(1, &["export", "--checkpoint", s(&empty), "--out", s(&dir.path().join("m.tflite"))]);
    assert_eq!(err.matches("bad magic").count(), 1, "{err}");
}

#[test]
fn prepare_refuses_a_truncated_png() {
    let dir = tempfile::tempdir().unwrap();
    for broken in ["img", "mask"] {
        let src = dir.path().join(format!("src-{broken}"));
        std::fs::create_dir_all(src.join("img")).unwrap();
        std::fs::create_dir_all(src.join("mask")).unwrap();
        for stem in ["a", "b"] {
            std::fs::write(src.join(format!("img/{stem}.png")), png_bytes(16, 12, false)).unwrap();
            std::fs::write(src.join(format!("mask/{stem}.png")), png_bytes(16, 12, true)).unwrap();
        }
        let victim = src.join(format!("{broken}/b.png"));
        let bytes = std::fs::read(&victim).unwrap();
        std::fs::write(&victim, &bytes[..bytes.len() - 20]).unwrap();
        let before = snapshots(&[&src]);
        let out = dir.path().join(format!("out-{broken}"));
        let err = fails(1, &["prepare", "--format", "folder", "--src", s(&src), "--out", s(&out)]);
        assert!(err.contains(s(&victim)), "{broken}: {err}");
        assert!(!out.exists(), "{broken}");
        assert_eq!(snapshots(&[&src]), before);
    }
}

/// Case 10, the one image rule: JPEG bytes named `.png` are decoded by content by every verb
/// (`prepare`, `run --image`, `predict`, and dataset loading in `eval`), with a warning that
/// names the file; `prepare` names its copy `.jpg`.
#[test]
fn jpeg_bytes_named_png_are_decoded_by_content_by_every_verb() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(src.join("img/walk")).unwrap();
    std::fs::create_dir_all(src.join("mask/walk")).unwrap();
    for i in 0..10 {
        let img = if i == 0 { jpeg_bytes(80, 60) } else { png_bytes(80, 60, false) };
        std::fs::write(src.join(format!("img/walk/f{i}.png")), img).unwrap();
        std::fs::write(src.join(format!("mask/walk/f{i}.png")), png_bytes(80, 60, true)).unwrap();
    }
    let mislabelled = src.join("img/walk/f0.png");
    let before = snapshots(&[&src]);
    let out = dir.path().join("prepared");
    let log = ok(&["prepare", "--format", "folder", "--src", s(&src), "--out", s(&out)]);
    // The second warning: one sequence leaves val and test empty.
    assert!(log.contains("decoded by content") && log.contains("f0.png") && log.contains("2 warning(s)") && log.contains("val and test empty"), "{log}");
    let copies: Vec<String> = snapshot(&out).into_keys().filter(|p| p.contains("/img/")).collect();
    assert!(copies.iter().any(|p| p.ends_with("f0.jpg")), "{copies:?}");
    assert!(copies.iter().filter(|p| p.ends_with(".png")).count() == 9, "{copies:?}");

    let model = model();
    let y = dir.path().join("y.npy");
    let log = ok(&["run", s(&model), "--image", s(&mislabelled), "--output", s(&y)]);
    assert!(log.contains("warning") && log.contains("f0.png"), "{log}");
    let pred = dir.path().join("pred");
    let log = ok(&["predict", s(&model), s(&mislabelled), "--out", s(&pred)]);
    assert!(log.contains("warning") && log.contains("f0.png"), "{log}");

    // A dataset with the mislabelled image in every split loads (eval): by content, warned.
    let data = dir.path().join("data");
    for split in ["train", "val", "test"] {
        std::fs::create_dir_all(data.join(split).join("img")).unwrap();
        std::fs::create_dir_all(data.join(split).join("mask")).unwrap();
        std::fs::copy(&mislabelled, data.join(split).join("img/x.png")).unwrap();
        std::fs::write(data.join(split).join("mask/x.png"), png_bytes(80, 60, true)).unwrap();
    }
    let log = ok(&["eval", "--model", s(&model), "--data", s(&data), "--no-oracle"]);
    assert!(log.contains("decoded by content"), "{log}");
    assert_eq!(snapshots(&[&src]), before);
}

/// Case 10: `.npy` headers with an overflowing shape or a misspelt `fortran_order` are
/// refused by `run --input`, naming the file; no output is written.
#[test]
fn malformed_npy_headers_are_refused_by_run() {
    let dir = tempfile::tempdir().unwrap();
    // One valid sample as nanou writes it, then its header edited (re-padded to its length).
    let good = nanou_engine::npy::NpyArray::from_i8(vec![1, 60, 80, 3], &[0; 60 * 80 * 3]).to_bytes();
    let edited = |name: &str, from: &str, to: &str| {
        let hlen = usize::from(u16::from_le_bytes([good[8], good[9]]));
        let header = std::str::from_utf8(&good[10..10 + hlen]).unwrap().trim_end().replace(from, to);
        let mut bytes = good[..10].to_vec();
        bytes.extend_from_slice(format!("{header:<0$}\n", hlen - 1).as_bytes());
        bytes.extend_from_slice(&good[10 + hlen..]);
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    // (2^58 + 1) samples of 14,400 bytes wrap to exactly one sample's bytes in 64 bits: an
    // unchecked product runs the file as one sample.
    let overflow = edited("overflow.npy", "(1, 60", "(288230376151711745, 60");
    let fals3 = edited("fals3.npy", "False", "Fals3");
    let model = model();
    let before = snapshots(&[dir.path(), &model]);
    for (p, what) in [(&overflow, "overflows"), (&fals3, "Fals3")] {
        let y = dir.path().join("y.npy");
        let err = fails(1, &["run", s(&model), "--input", s(p), "--output", s(&y)]);
        assert!(err.contains(s(p)) && err.contains(what), "{err}");
        assert!(!y.exists());
    }
    assert_eq!(snapshots(&[dir.path(), &model]), before);
}

/// `--device cuda` in a build without CUDA is an error before anything is read or written; a
/// CUDA build probes the driver there too (`train::cuda_device`), which needs a GPU machine.
#[cfg(not(feature = "cuda"))]
#[test]
fn device_cuda_without_the_feature_is_refused_before_out_is_touched() {
    let dir = tempfile::tempdir().unwrap();
    let (data, out) = (dir.path().join("data"), dir.path().join("out"));
    synth(&data, 1);
    let before = snapshot(&data);
    let err = fails(1, &["train", "teacher", "--data", s(&data), "--out", s(&out), "--device", "cuda"]);
    assert!(err.contains("--device cuda needs a build with `--features cuda`"), "{err}");
    assert!(!out.exists(), "--out was created");
    assert_eq!(snapshot(&data), before);
}

/// `--threads` only changes who does the work: `eval` on 1 and 2 threads prints the same
/// result, `run` on 1 and 3 threads writes the same bytes, and 0 threads is an error.
/// (Also here: the other edges of `run`'s batch, thread counts past the cores and no samples.)
#[test]
fn thread_count_changes_nothing_but_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    support::tiny_data(&data);
    let model = model();
    let eval = |t: &str| ok(&["eval", "--model", s(&model), "--data", s(&data), "--no-oracle", "--json", "--threads", t]);
    assert_eq!(eval("1"), eval("2"));
    let err = fails(1, &["eval", "--model", s(&model), "--data", s(&data), "--no-oracle", "--threads", "0"]);
    assert!(err.contains("--threads"), "{err}");

    let x = dir.path().join("x.npy");
    let batch: Vec<i8> = (0..5 * 60 * 80 * 3).map(|i: i32| (i.wrapping_mul(2_654_435_761u32 as i32) >> 24) as i8).collect();
    std::fs::write(&x, nanou_engine::npy::NpyArray::from_i8(vec![5, 60, 80, 3], &batch).to_bytes()).unwrap();
    let run = |t: &str| {
        let y = dir.path().join(format!("y{t}.npy"));
        ok(&["run", s(&model), "--input", s(&x), "--output", s(&y), "--threads", t]);
        std::fs::read(y).unwrap()
    };
    assert!(run("1") == run("3"), "run --threads 1 and 3 wrote different outputs");
    // A count far past the cores is refused at once, naming the limit (it used to sit silent
    // for minutes starting threads).
    let err = fails(1, &["run", s(&model), "--input", s(&x), "--output", s(&dir.path().join("many.npy")), "--threads", "99999999"]);
    assert!(err.contains("per core") && !dir.path().join("many.npy").exists(), "{err}");

    // An input with no samples is an error, not "0 sample(s) … inf µs/sample" and exit 0.
    let empty = dir.path().join("empty.npy");
    std::fs::write(&empty, nanou_engine::npy::NpyArray::from_i8(vec![0, 60, 80, 3], &[]).to_bytes()).unwrap();
    let out = dir.path().join("none.npy");
    let err = fails(1, &["run", s(&model), "--input", s(&empty), "--output", s(&out)]);
    assert!(err.contains("0 samples") && !out.exists(), "{err}");
}
