//! Synthetic terrain: determinism, on-disk round trip, and hardness for a colour-only classifier.

use nanou_data::colour_baseline::ColourBaseline;
use nanou_data::synth::{Preset, SynthConfig, generate, in_memory, render_frame};
use nanou_data::{Dataset, INPUT_H, INPUT_W, LoadOptions, Split};

fn small(preset: Preset) -> SynthConfig {
    SynthConfig { sequences: 4, frames: 3, seed: 11, preset, ..Default::default() }
}

#[test]
fn same_seed_gives_same_bytes_and_other_seeds_differ() {
    for preset in [Preset::Garden, Preset::Field] {
        let cfg = small(preset);
        let a = render_frame(&cfg, 2, 1, Split::Train).unwrap();
        let b = render_frame(&cfg, 2, 1, Split::Train).unwrap();
        assert_eq!(a, b);
        let c = render_frame(&SynthConfig { seed: 12, ..cfg.clone() }, 2, 1, Split::Train).unwrap();
        assert_ne!(a.rgb, c.rgb);
        assert_eq!(a.rgb.len(), INPUT_H * INPUT_W * 3);
        assert!(a.mask.iter().all(|&m| m <= 1));
    }
}

#[test]
fn neighbouring_frames_are_correlated_but_not_identical() {
    let cfg = SynthConfig { jpeg: false, ..small(Preset::Garden) };
    let diff = |a: &[u8], b: &[u8]| a.iter().zip(b).map(|(x, y)| (*x as f64 - *y as f64).abs()).sum::<f64>() / a.len() as f64;
    let f0 = render_frame(&cfg, 1, 0, Split::Train).unwrap();
    let f1 = render_frame(&cfg, 1, 1, Split::Train).unwrap();
    let other = render_frame(&cfg, 3, 0, Split::Train).unwrap();
    let near = diff(&f0.rgb, &f1.rgb);
    let far = diff(&f0.rgb, &other.rgb);
    assert!(near > 0.0 && near < far, "near {near} far {far}");
}

#[test]
fn generated_folder_is_deterministic_and_loads_back_exactly() {
    let t = tempfile::tempdir().unwrap();
    let cfg = small(Preset::Field);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    let sa = generate(&a, &cfg, &|| {}).unwrap();
    generate(&b, &cfg, &|| {}).unwrap();
    assert_eq!(std::fs::read(a.join("split.json")).unwrap(), std::fs::read(b.join("split.json")).unwrap());
    assert_eq!(sa.frames.iter().sum::<usize>(), 12);
    assert_eq!(sa.sequences, [2, 1, 1]);
    for sp in Split::ALL {
        let disk = Dataset::open(&a, sp, &LoadOptions { strict: true, ..Default::default() }).unwrap();
        let mem = in_memory(&cfg, sp).unwrap();
        assert_eq!(disk.samples(), mem.samples(), "split {sp}");
    }
    // Refuses to write into a non-empty folder.
    assert!(generate(&a, &cfg, &|| {}).is_err());
}

#[test]
fn label_noise_touches_train_masks_only() {
    let clean = SynthConfig { sequences: 8, ..small(Preset::Garden) };
    let noisy = SynthConfig { label_noise: 1.0, ..clean.clone() };
    let (mut with_path, mut changed) = (0, 0);
    for seq in 0..8 {
        let c = render_frame(&clean, seq, 1, Split::Train).unwrap();
        let n = render_frame(&noisy, seq, 1, Split::Train).unwrap();
        assert_eq!(c.rgb, n.rgb);
        if c.mask.contains(&1) {
            with_path += 1;
            changed += (c.mask != n.mask) as usize;
        }
        let v = render_frame(&clean, seq, 1, Split::Val).unwrap();
        assert_eq!(v, render_frame(&noisy, seq, 1, Split::Val).unwrap());
    }
    // Erosion, dilation and holes all change a mask that has a path.
    assert!(with_path >= 3 && changed == with_path, "{changed} of {with_path} train masks changed");
}

/// The best per-pixel colour classifier (fit on train) must not solve the test split: the path
/// has to be found from context (datasets.md §2.3). Also checks the masks are not degenerate.
fn assert_hard(preset: Preset) {
    let cfg = SynthConfig { sequences: 100, frames: 3, seed: 0, preset, ..Default::default() };
    let train = in_memory(&cfg, Split::Train).unwrap();
    let test = in_memory(&cfg, Split::Test).unwrap();
    let model = ColourBaseline::fit(&train);
    let miou = model.score(&test).miou();
    let path: usize = test.samples().iter().map(|s| s.mask.iter().filter(|&&m| m == 1).count()).sum();
    let frac = path as f64 / (test.len() * INPUT_H * INPUT_W) as f64;
    eprintln!("{preset:?}: colour-baseline test mIoU {miou:.3}, path fraction {frac:.3}, {} test frames", test.len());
    assert!(miou <= 0.65, "{preset:?}: colour alone reaches mIoU {miou:.3}");
    assert!((0.1..0.5).contains(&frac), "{preset:?}: path fraction {frac:.3}");
}

#[test]
fn garden_is_hard_for_a_colour_only_classifier() {
    assert_hard(Preset::Garden);
}

#[test]
fn field_is_hard_for_a_colour_only_classifier() {
    assert_hard(Preset::Field);
}

/// Fewer sequences than splits would leave a split empty (every split takes whole sequences):
/// refused before anything is made, naming the count; one per split is enough.
#[test]
fn fewer_sequences_than_splits_are_refused() {
    for n in [1, 2] {
        let err = nanou_data::synth::validate(&SynthConfig { sequences: n, ..small(Preset::Garden) }).unwrap_err().to_string();
        assert!(err.contains("sequences") && err.contains(&format!("{n} is fewer than the 3 splits")), "{err}");
    }
    nanou_data::synth::validate(&SynthConfig { sequences: 3, ..small(Preset::Garden) }).unwrap();
    // Without a test split, two sequences are enough.
    nanou_data::synth::validate(&SynthConfig { sequences: 2, ratios: [0.8, 0.2, 0.0], ..small(Preset::Garden) }).unwrap();
}
