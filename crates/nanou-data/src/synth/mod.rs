//! Procedural terrain: sequences of correlated frames with exact traversability masks.
//!
//! Follows `docs/datasets.md` §2: 3× supersampled perspective ground plane with a curving,
//! ragged, sometimes forking (15 %) or absent (5 %) path; world-anchored fBm textures;
//! overlapping path/vegetation palettes with ~20 % cross-mixing; bush or crop-row billboards;
//! rocks and puddles; cast shadows across the boundary; exposure, white balance, gamma,
//! vignette, motion/defocus blur, noise and JPEG; optional label noise on train only.
//!
//! Determinism: every frame is a pure function of `(seed, preset, sequence, frame)`; splits are
//! a pure function of the sequence list. Same config → same bytes.

pub mod camera;
pub mod noise;
pub mod preset;
pub mod render;
pub mod scene;

use std::collections::BTreeMap;
use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

pub use preset::Preset;
pub use scene::Frame;

use crate::dataset::{Dataset, Sample};
use crate::error::DataError;
use crate::layout::{IMG_DIR, MANIFEST_FILE, MASK_DIR};
use crate::manifest::{MANIFEST_VERSION, ManifestEntry, SplitManifest, sha256_hex};
use crate::preprocess::normalize;
use crate::split::{DEFAULT_RATIOS, Split, assign_sequences};
use crate::{INPUT_H, INPUT_W};

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    /// Number of sequences ("videos").
    pub sequences: usize,
    /// Frames per sequence.
    pub frames: usize,
    /// Master seed.
    pub seed: u64,
    /// Scene preset.
    pub preset: Preset,
    /// Round-trip every frame through JPEG at quality 25–85 (as the OV2640 delivers).
    pub jpeg: bool,
    /// Probability that a *train* frame's mask is perturbed (1-px erosion/dilation or holes).
    pub label_noise: f32,
    /// Train/val/test fractions, applied to whole sequences.
    pub ratios: [f64; 3],
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self { sequences: 20, frames: 50, seed: 0, preset: Preset::Garden, jpeg: true, label_noise: 0.0, ratios: DEFAULT_RATIOS }
    }
}

/// One generated frame at `INPUT_H`×`INPUT_W`.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthFrame {
    /// RGB8, HWC.
    pub rgb: Vec<u8>,
    /// Labels 0/1.
    pub mask: Vec<u8>,
    /// Sequence id, `seq_NNNN`.
    pub sequence: String,
    /// File name, `seq_NNNN_FFFFFF.png`.
    pub name: String,
    /// The split of its sequence.
    pub split: Split,
}

/// Counts reported after generation.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthSummary {
    /// Frames written per split (train, val, test).
    pub frames: [usize; 3],
    /// Sequences per split.
    pub sequences: [usize; 3],
    /// Fraction of all pixels that are traversable.
    pub path_fraction: f64,
    /// Frames whose mask is empty (no-path sequences, or path fully occluded).
    pub empty_masks: usize,
}

/// The sequence id of sequence `i`.
pub fn sequence_name(i: usize) -> String {
    format!("seq_{i:04}")
}

/// The split of every sequence: whole sequences, 70/20/10 by default.
pub fn sequence_splits(cfg: &SynthConfig) -> Vec<Split> {
    let sizes: BTreeMap<String, usize> = (0..cfg.sequences).map(|i| (sequence_name(i), cfg.frames)).collect();
    let by_name = assign_sequences(&sizes, cfg.ratios);
    (0..cfg.sequences).map(|i| by_name[&sequence_name(i)]).collect()
}

/// Checks the counts against [`crate::limits`] (before anything is allocated) and the
/// label-noise probability.
pub fn validate(cfg: &SynthConfig) -> Result<(), DataError> {
    use crate::limits::{MAX_SYNTH_FRAMES, MAX_SYNTH_SEQUENCES, MAX_SYNTH_TOTAL_FRAMES, check_count};
    if cfg.sequences == 0 || cfg.frames == 0 {
        return Err(DataError::InvalidParameter { field: "sequences/frames", reason: "must be at least 1".into() });
    }
    // Splits take whole sequences: with fewer sequences than splits, one split is empty and
    // every later training or evaluation on the set fails.
    let splits = cfg.ratios.iter().filter(|&&r| r > 0.0).count();
    if cfg.sequences < splits {
        return Err(DataError::InvalidParameter {
            field: "sequences",
            reason: format!("{} is fewer than the {splits} splits (train, val, test), which each take whole sequences", cfg.sequences),
        });
    }
    check_count("--sequences", cfg.sequences, MAX_SYNTH_SEQUENCES)?;
    check_count("--frames", cfg.frames, MAX_SYNTH_FRAMES)?;
    check_count("--sequences × --frames", cfg.sequences.saturating_mul(cfg.frames), MAX_SYNTH_TOTAL_FRAMES)?;
    if !(0.0..=1.0).contains(&cfg.label_noise) {
        return Err(DataError::InvalidParameter { field: "label_noise", reason: format!("{} not in 0..=1", cfg.label_noise) });
    }
    Ok(())
}

/// SAM-like label noise: 1-px erosion or dilation of the traversable region, or small holes.
fn perturb_labels(mask: &mut [u8], rng: &mut ChaCha8Rng) {
    let (w, h) = (INPUT_W, INPUT_H);
    let src = mask.to_vec();
    let at = |x: i64, y: i64| src[(y.clamp(0, h as i64 - 1) as usize) * w + x.clamp(0, w as i64 - 1) as usize];
    match rng.random_range(0..3) {
        kind @ 0..=1 => {
            let target = kind as u8; // 0: erosion (any bg neighbour → bg); 1: dilation.
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    if [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|(dx, dy)| at(x + dx, y + dy) == target) {
                        mask[y as usize * w + x as usize] = target;
                    }
                }
            }
        }
        _ => {
            // Holes sit inside the traversable region, where SAM-style masks drop them.
            let inside: Vec<usize> = (0..w * h).filter(|&i| src[i] == 1).collect();
            if inside.is_empty() {
                return;
            }
            for _ in 0..rng.random_range(1..4) {
                let c = inside[rng.random_range(0..inside.len())];
                let (cx, cy, r) = ((c % w) as i64, (c / w) as i64, rng.random_range(1..4) as i64);
                for y in (cy - r).max(0)..(cy + r + 1).min(h as i64) {
                    for x in (cx - r).max(0)..(cx + r + 1).min(w as i64) {
                        if (x - cx).pow(2) + (y - cy).pow(2) <= r * r {
                            mask[y as usize * w + x as usize] = 0;
                        }
                    }
                }
            }
        }
    }
}

/// Renders frame `frame` of sequence `seq` (whose split is `split`).
pub fn render_frame(cfg: &SynthConfig, seq: usize, frame: usize, split: Split) -> Result<SynthFrame, DataError> {
    let fr = Frame::new(cfg.seed, cfg.preset, seq as u64, frame as u64);
    let (rgb, mut mask) = render::render(&fr);
    let rgb = camera::expose(&rgb, &fr, cfg.jpeg)?;
    if split == Split::Train && cfg.label_noise > 0.0 {
        let mut rng = ChaCha8Rng::seed_from_u64(noise::hash(&[fr.seed, 0x1abe1]));
        if rng.random::<f32>() < cfg.label_noise {
            perturb_labels(&mut mask, &mut rng);
        }
    }
    let sequence = sequence_name(seq);
    Ok(SynthFrame { name: format!("{sequence}_{frame:06}.png"), sequence, rgb, mask, split })
}

/// Every (sequence, frame) of the config, in order, with its split.
fn jobs(cfg: &SynthConfig) -> Vec<(usize, usize, Split)> {
    let splits = sequence_splits(cfg);
    (0..cfg.sequences).flat_map(|s| (0..cfg.frames).map(move |f| (s, f))).map(|(s, f)| (s, f, splits[s])).collect()
}

/// Generates one split in memory (no files), as a [`Dataset`] in frame order.
pub fn in_memory(cfg: &SynthConfig, split: Split) -> Result<Dataset, DataError> {
    validate(cfg)?;
    let wanted: Vec<_> = jobs(cfg).into_iter().filter(|j| j.2 == split).collect();
    let samples = wanted
        .par_iter()
        .map(|&(s, f, sp)| {
            let fr = render_frame(cfg, s, f, sp)?;
            Ok(Sample { image: normalize(&fr.rgb), mask: fr.mask, name: fr.name, sequence: fr.sequence })
        })
        .collect::<Result<Vec<_>, DataError>>()?;
    Ok(Dataset::from_samples(split, samples))
}

fn encode_png(path: &Path, pixels: &[u8], color: image::ExtendedColorType) -> Result<Vec<u8>, DataError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    let enc = PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive);
    image::ImageEncoder::write_image(enc, pixels, INPUT_W as u32, INPUT_H as u32, color)
        .map_err(|source| DataError::Encode { path: path.to_path_buf(), source })?;
    Ok(bytes)
}

fn write_frame(out: &Path, fr: &SynthFrame) -> Result<ManifestEntry, DataError> {
    let image = format!("{}/{IMG_DIR}/{}", fr.split.dir_name(), fr.name);
    let mask = format!("{}/{MASK_DIR}/{}", fr.split.dir_name(), fr.name);
    let img_bytes = encode_png(&out.join(&image), &fr.rgb, image::ExtendedColorType::Rgb8)?;
    let grey: Vec<u8> = fr.mask.iter().map(|&m| if m == 1 { 255 } else { 0 }).collect();
    let mask_bytes = encode_png(&out.join(&mask), &grey, image::ExtendedColorType::L8)?;
    std::fs::write(out.join(&image), &img_bytes).map_err(|e| DataError::io(out.join(&image), e))?;
    std::fs::write(out.join(&mask), &mask_bytes).map_err(|e| DataError::io(out.join(&mask), e))?;
    Ok(ManifestEntry {
        split: fr.split,
        sequence: fr.sequence.clone(),
        image,
        mask,
        image_sha256: sha256_hex(&img_bytes),
        mask_sha256: sha256_hex(&mask_bytes),
    })
}

/// The command line that reproduces `cfg` (recorded in `split.json`).
pub fn describe(cfg: &SynthConfig) -> String {
    let mut s = format!(
        "nanou synth --sequences {} --frames {} --seed {} --preset {}",
        cfg.sequences,
        cfg.frames,
        cfg.seed,
        cfg.preset.name()
    );
    if !cfg.jpeg {
        s += " --no-jpeg";
    }
    if cfg.label_noise > 0.0 {
        s += &format!(" --label-noise {}", cfg.label_noise);
    }
    s
}

/// Generates the dataset into `out` (absent or empty) in the canonical layout, with
/// `split.json`. Frames render in parallel; `on_frame` is called once per finished frame.
/// All or nothing: the set is built beside `out` and renamed into place when complete.
pub fn generate(target: &Path, cfg: &SynthConfig, on_frame: &(dyn Fn() + Sync)) -> Result<SynthSummary, DataError> {
    validate(cfg)?;
    let staged = nanou_io::StagedDir::new(target, nanou_io::IfOccupied::Refuse)?;
    let out = staged.path();
    for sp in Split::ALL {
        for sub in [IMG_DIR, MASK_DIR] {
            let d = out.join(sp.dir_name()).join(sub);
            std::fs::create_dir_all(&d).map_err(|e| DataError::io(&d, e))?;
        }
    }
    let results: Vec<(ManifestEntry, usize)> = jobs(cfg)
        .par_iter()
        .map(|&(s, f, sp)| {
            let fr = render_frame(cfg, s, f, sp)?;
            let entry = write_frame(out, &fr)?;
            on_frame();
            Ok((entry, fr.mask.iter().filter(|&&m| m == 1).count()))
        })
        .collect::<Result<_, DataError>>()?;
    let mut summary = SynthSummary { frames: [0; 3], sequences: [0; 3], path_fraction: 0.0, empty_masks: 0 };
    let mut path_px = 0usize;
    for (e, n) in &results {
        summary.frames[e.split as usize] += 1;
        summary.empty_masks += (*n == 0) as usize;
        path_px += n;
    }
    for sp in sequence_splits(cfg) {
        summary.sequences[sp as usize] += 1;
    }
    summary.path_fraction = path_px as f64 / (results.len() * INPUT_W * INPUT_H) as f64;
    let mut files: Vec<ManifestEntry> = results.into_iter().map(|r| r.0).collect();
    files.sort_by(|a, b| a.split.cmp(&b.split).then_with(|| a.image.cmp(&b.image)));
    let manifest = SplitManifest { version: MANIFEST_VERSION, ratios: cfg.ratios, generator: describe(cfg), files };
    manifest.write(&out.join(MANIFEST_FILE))?;
    staged.publish()?;
    Ok(summary)
}
