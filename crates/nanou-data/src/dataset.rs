//! Loading a split of the canonical layout into memory at the network's input size.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use rayon::prelude::*;

use crate::error::DataError;
use crate::ignore_value::effective_ignore_value;
use crate::image_file::read_image;
use crate::layout::{IMG_DIR, MANIFEST_FILE, MASK_DIR, Pair, pair_folders};
use crate::manifest::{SplitManifest, sha256_file};
use crate::mask::binarize;
use crate::naming::{frame_order, sequence_from_name};
use crate::preprocess::{normalize, resize_mask, resize_rgb};
use crate::split::Split;
use nanou_tflite::contract::{INPUT_H, INPUT_W};

/// One preprocessed image/mask pair at `INPUT_H`×`INPUT_W`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// `H·W·3` floats, HWC, normalized `x = (rgb/255 − 0.5)/0.5`.
    pub image: Vec<f32>,
    /// `H·W` labels: 0 = not traversable, 1 = traversable, 255 = ignore.
    pub mask: Vec<u8>,
    /// The image file's name (with extension).
    pub name: String,
    /// Sequence id (from `split.json` if present, else from the file name).
    pub sequence: String,
}

/// How to load a dataset.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// Reject non-binary masks instead of thresholding them at 128 with a warning.
    pub strict: bool,
    /// A raw mask value that means "ignore" (label 255 in `Sample::mask`). `None`: the value
    /// `ROOT/prepare.json` declares (`nanou prepare --ignore-value`), else no ignore.
    pub ignore_value: Option<u8>,
    /// Check image and mask sha256 against `split.json` when a manifest is present.
    pub verify_checksums: bool,
    /// Print the non-binary-mask warning to stderr (the count is always in `Dataset`).
    pub warn: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self { strict: false, ignore_value: None, verify_checksums: true, warn: true }
    }
}

/// All samples of one split, preloaded at `INPUT_H`×`INPUT_W`, in natural frame order
/// (sequence, then numeric frame number, then name).
#[derive(Clone, Debug)]
pub struct Dataset {
    split: Split,
    samples: Vec<Sample>,
    non_binary_pixels: u64,
    non_binary_masks: usize,
    extension_mismatches: usize,
}

struct Loaded {
    sample: Sample,
    non_binary: u64,
    /// Files whose extension names another format than their content ([`crate::image_file`]).
    mismatches: Vec<String>,
}

fn load_pair(pair: &Pair, sequence: String, opts: &LoadOptions) -> Result<Loaded, DataError> {
    let (img, mask) = (read_image(&pair.image)?, read_image(&pair.mask)?);
    let mismatches = [img.mismatch(&pair.image), mask.mismatch(&pair.mask)].into_iter().flatten().collect();
    let (img, mask) = (img.image.to_rgb8(), mask.image.to_luma8());
    if img.dimensions() != mask.dimensions() {
        return Err(DataError::SizeMismatch {
            image: pair.image.clone(),
            mask: pair.mask.clone(),
            image_w: img.width(),
            image_h: img.height(),
            mask_w: mask.width(),
            mask_h: mask.height(),
        });
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let b = binarize(mask.as_raw(), opts.ignore_value);
    if opts.strict && b.non_binary > 0 {
        return Err(DataError::NonBinaryMask { path: pair.mask.clone(), count: b.non_binary });
    }
    let rgb = resize_rgb(img.as_raw(), w, h, INPUT_W, INPUT_H);
    let labels = resize_mask(&b.labels, w, h, INPUT_W, INPUT_H);
    let sample = Sample { image: normalize(&rgb), mask: labels, name: pair.name(), sequence };
    Ok(Loaded { sample, non_binary: b.non_binary, mismatches })
}

fn manifest_sequences(root: &Path, split: Split, pairs: &[Pair], opts: &LoadOptions) -> Result<Option<BTreeMap<String, String>>, DataError> {
    let path = root.join(MANIFEST_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let m = SplitManifest::read(&path)?;
    let seqs = m.sequences_of(split);
    let missing: Vec<String> = pairs.iter().map(Pair::name).filter(|n| !seqs.contains_key(n)).collect();
    if !missing.is_empty() {
        return Err(DataError::Manifest {
            path,
            reason: format!("files of split {split} not listed: {}", missing.join(", ")),
        });
    }
    if opts.verify_checksums {
        verify_checksums(root, &path, &m, split)?;
    }
    Ok(Some(seqs))
}

fn verify_checksums(root: &Path, path: &Path, m: &SplitManifest, split: Split) -> Result<(), DataError> {
    let entries: Vec<_> = m.files.iter().filter(|e| e.split == split).collect();
    entries.par_iter().try_for_each(|e| {
        for (rel, want) in [(&e.image, &e.image_sha256), (&e.mask, &e.mask_sha256)] {
            let got = sha256_file(&root.join(rel))?;
            if &got != want {
                return Err(DataError::Manifest {
                    path: path.to_path_buf(),
                    reason: format!("sha256 of {rel} is {got}, manifest says {want}"),
                });
            }
        }
        Ok(())
    })
}

impl Dataset {
    /// Loads split `split` of the dataset at `root` (layout `root/<split>/{img,mask}`).
    ///
    /// Errors name the file or folder at fault: missing or empty folders, unpaired files,
    /// size mismatches, undecodable images, non-binary masks under `strict`, and manifest
    /// problems (unlisted files, checksum mismatch).
    pub fn open(root: &Path, split: Split, opts: &LoadOptions) -> Result<Self, DataError> {
        let dir = root.join(split.dir_name());
        if !dir.is_dir() {
            return Err(DataError::MissingDir { path: dir });
        }
        let pairs = pair_folders(&dir, &dir.join(IMG_DIR), &dir.join(MASK_DIR))?;
        let seqs = manifest_sequences(root, split, &pairs, opts)?;
        // `prepare.json` may declare the raw value its masks use for ignored pixels.
        let opts = &LoadOptions { ignore_value: effective_ignore_value(root, opts.ignore_value)?, ..opts.clone() };
        let sequence_of = |p: &Pair| match &seqs {
            Some(m) => m[&p.name()].clone(),
            None => sequence_from_name(&p.name()),
        };
        let loaded: Vec<Loaded> =
            pairs.par_iter().map(|p| load_pair(p, sequence_of(p), opts)).collect::<Result<_, _>>()?;
        let non_binary_masks = loaded.iter().filter(|l| l.non_binary > 0).count();
        let non_binary_pixels = loaded.iter().map(|l| l.non_binary).sum();
        let mismatches: Vec<&String> = loaded.iter().flat_map(|l| &l.mismatches).collect();
        if opts.warn && !mismatches.is_empty() {
            // Not eprintln!, as below.
            let _ = writeln!(
                std::io::stderr(),
                "warning: {}: {} file(s) decoded by content, not by extension, e.g. {}",
                dir.display(),
                mismatches.len(),
                mismatches[0]
            );
        }
        let extension_mismatches = mismatches.len();
        let mut samples: Vec<Sample> = loaded.into_iter().map(|l| l.sample).collect();
        samples.sort_by(|a, b| frame_order(&a.sequence, &a.name, &b.sequence, &b.name));
        if opts.warn && non_binary_masks > 0 {
            // Not eprintln!: that panics on a closed stderr (`nanou train … 2>&1 | head`).
            let _ = writeln!(
                std::io::stderr(),
                "warning: {}: {non_binary_masks} masks had {non_binary_pixels} non-binary pixels, thresholded at 128",
                dir.display()
            );
        }
        Ok(Self { split, samples, non_binary_pixels, non_binary_masks, extension_mismatches })
    }

    /// Builds a dataset from samples already in memory (e.g. generated on the fly).
    pub fn from_samples(split: Split, samples: Vec<Sample>) -> Self {
        Self { split, samples, non_binary_pixels: 0, non_binary_masks: 0, extension_mismatches: 0 }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when there are no samples (never for a dataset returned by [`Dataset::open`]).
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Sample `i`. Panics if `i >= len()`, like slice indexing.
    pub fn get(&self, i: usize) -> &Sample {
        &self.samples[i]
    }

    /// All samples in natural frame order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The split this dataset was loaded from.
    pub fn split(&self) -> Split {
        self.split
    }

    /// Total mask pixels that were neither 0 nor 255 and got thresholded.
    pub fn non_binary_pixels(&self) -> u64 {
        self.non_binary_pixels
    }

    /// Number of masks that had at least one non-binary pixel.
    pub fn non_binary_masks(&self) -> usize {
        self.non_binary_masks
    }

    /// Image and mask files whose extension names another format than their content (decoded
    /// by content, see [`crate::image_file`]).
    pub fn extension_mismatches(&self) -> usize {
        self.extension_mismatches
    }

    /// Distinct sequence ids, sorted.
    pub fn sequences(&self) -> Vec<String> {
        let mut s: Vec<String> = self.samples.iter().map(|x| x.sequence.clone()).collect();
        s.dedup();
        s.sort();
        s.dedup();
        s
    }
}
