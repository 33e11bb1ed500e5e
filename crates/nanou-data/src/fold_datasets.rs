//! Writes each cross-validation fold as a dataset in the canonical layout.
//!
//! Fold `i` becomes `DST/fold<i>/` with `train/` (training sequences), `val/` (the
//! early-stopping sequences) and `test/` (the scored fold), whose files are symbolic links to
//! the source frames (copies where links are unavailable), plus a `split.json` that keeps the
//! source's sequence ids and checksums. Any `nanou` verb then runs on a fold unchanged:
//! `nanou train --data DST/fold<i>` stops early on the held-apart sequences and
//! `--split test` scores the fold. Only the source's train and val splits are read; its test
//! split is never touched.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::DataError;
use crate::folds::Fold;
use crate::formats::plan::PREPARE_FILE;
use crate::layout::{IMG_DIR, MANIFEST_FILE, MASK_DIR, Pair, file_name, pair_folders};
use crate::manifest::{MANIFEST_VERSION, ManifestEntry, SplitManifest, sha256_file};
use crate::naming::sequence_from_name;
use crate::split::Split;

/// One source image/mask pair and its sequence.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SourceFrame {
    /// The source split it came from.
    pub split: Split,
    /// The image file.
    pub image: PathBuf,
    /// The mask file.
    pub mask: PathBuf,
    /// The image's file name.
    pub name: String,
    /// Sequence id (from the source `split.json`, else from the name).
    pub sequence: String,
}

/// The frames of `splits` of the dataset at `root`, without decoding any image.
pub fn list_frames(root: &Path, splits: &[Split]) -> Result<Vec<SourceFrame>, DataError> {
    let manifest_path = root.join(MANIFEST_FILE);
    let manifest = if manifest_path.is_file() { Some(SplitManifest::read(&manifest_path)?) } else { None };
    let mut frames = Vec::new();
    for &split in splits {
        let dir = root.join(split.dir_name());
        if !dir.is_dir() {
            return Err(DataError::MissingDir { path: dir });
        }
        let pairs = pair_folders(&dir, &dir.join(IMG_DIR), &dir.join(MASK_DIR))?;
        let seqs = manifest.as_ref().map(|m| m.sequences_of(split));
        for Pair { image, mask } in pairs {
            let name = file_name(&image);
            let sequence = match &seqs {
                Some(m) => m.get(&name).cloned().ok_or_else(|| DataError::Manifest {
                    path: manifest_path.clone(),
                    reason: format!("{split}/{IMG_DIR}/{name} is not listed"),
                })?,
                None => sequence_from_name(&name),
            };
            frames.push(SourceFrame { split, image, mask, name, sequence });
        }
    }
    Ok(frames)
}

/// Frames per sequence.
pub fn sequence_sizes(frames: &[SourceFrame]) -> BTreeMap<String, usize> {
    let mut sizes = BTreeMap::new();
    for f in frames {
        *sizes.entry(f.sequence.clone()).or_insert(0) += 1;
    }
    sizes
}

/// The folder of fold `index` under `dst`.
pub fn fold_dir(dst: &Path, index: usize) -> PathBuf {
    dst.join(format!("fold{index}"))
}

/// Whether `dir` holds nothing but fold folders (`fold0`, `fold1`, …) whose `split.json` a
/// generator starting with `generator` wrote: a fold set [`write_folds`] made, which its maker
/// may replace, as opposed to a user's folder of the same name.
pub fn is_fold_set_of(dir: &Path, generator: &str) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else { return false };
    entries.into_iter().all(|e| {
        e.is_ok_and(|e| {
            let numbered = e.file_name().to_str().and_then(|n| n.strip_prefix("fold")).is_some_and(|i| i.parse::<usize>().is_ok());
            numbered && SplitManifest::read(&e.path().join(MANIFEST_FILE)).is_ok_and(|m| m.generator.starts_with(generator))
        })
    })
}

/// Writes every fold under `dst` (which must be absent or empty): built beside it, then
/// renamed (`nanou_io::StagedDir`), so a crash never leaves a half-written fold set behind. `source_root` is the dataset the
/// frames came from (its `prepare.json`, if any, is copied so the ignore value carries over).
pub fn write_folds(dst: &Path, source_root: &Path, folds: &[Fold], frames: &[SourceFrame], generator: &str) -> Result<(), DataError> {
    let staged = nanou_io::StagedDir::new(dst, nanou_io::IfOccupied::Refuse)?;
    let part = staged.path();
    // Checksums once per frame, shared by all folds.
    let sums: Vec<(String, String)> =
        frames.par_iter().map(|f| Ok((sha256_file(&f.image)?, sha256_file(&f.mask)?))).collect::<Result<_, DataError>>()?;
    for fold in folds {
        write_fold(&fold_dir(part, fold.index), source_root, fold, frames, &sums, &format!("{generator} (fold {})", fold.index))?;
    }
    staged.publish()?;
    Ok(())
}

fn write_fold(
    dir: &Path,
    source_root: &Path,
    fold: &Fold,
    frames: &[SourceFrame],
    sums: &[(String, String)],
    generator: &str,
) -> Result<(), DataError> {
    let split_of: BTreeMap<&str, Split> = [(&fold.train, Split::Train), (&fold.early_stop, Split::Val), (&fold.scored, Split::Test)]
        .into_iter()
        .flat_map(|(seqs, sp)| seqs.iter().map(move |s| (s.as_str(), sp)))
        .collect();
    for sp in Split::ALL {
        for sub in [IMG_DIR, MASK_DIR] {
            let d = dir.join(sp.dir_name()).join(sub);
            std::fs::create_dir_all(&d).map_err(|e| DataError::io(&d, e))?;
        }
    }
    let mut files = Vec::with_capacity(frames.len());
    let mut counts = [0usize; 3];
    for (f, (image_sha256, mask_sha256)) in frames.iter().zip(sums) {
        let Some(&sp) = split_of.get(f.sequence.as_str()) else { continue };
        let image = format!("{}/{IMG_DIR}/{}", sp.dir_name(), f.name);
        let mask = format!("{}/{MASK_DIR}/{}", sp.dir_name(), file_name(&f.mask));
        for (src, rel) in [(&f.image, &image), (&f.mask, &mask)] {
            let target = dir.join(rel);
            if target.exists() {
                return Err(DataError::InvalidParameter {
                    field: "data",
                    reason: format!("two source frames are named {rel} in fold {}; file names must be unique across train and val", fold.index),
                });
            }
            link_or_copy(src, &target)?;
        }
        counts[sp as usize] += 1;
        files.push(ManifestEntry { split: sp, sequence: f.sequence.clone(), image, mask, image_sha256: image_sha256.clone(), mask_sha256: mask_sha256.clone() });
    }
    files.sort_by(|a, b| (a.split, &a.image).cmp(&(b.split, &b.image)));
    let total = counts.iter().sum::<usize>().max(1) as f64;
    let ratios = counts.map(|c| c as f64 / total);
    SplitManifest { version: MANIFEST_VERSION, ratios, generator: generator.to_string(), files }.write(&dir.join(MANIFEST_FILE))?;
    let side = source_root.join(PREPARE_FILE);
    if side.is_file() {
        let to = dir.join(PREPARE_FILE);
        std::fs::copy(&side, &to).map_err(|e| DataError::io(&to, e))?;
    }
    Ok(())
}

#[cfg(unix)]
fn link_or_copy(src: &Path, dst: &Path) -> Result<(), DataError> {
    let abs = std::fs::canonicalize(src).map_err(|e| DataError::io(src, e))?;
    std::os::unix::fs::symlink(&abs, dst).map_err(|e| DataError::io(dst, e))
}

#[cfg(not(unix))]
fn link_or_copy(src: &Path, dst: &Path) -> Result<(), DataError> {
    std::fs::copy(src, dst).map(|_| ()).map_err(|e| DataError::io(dst, e))
}
