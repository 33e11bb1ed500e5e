//! TinyAgri (Nano-U's own dataset): frames `…frame<N>.png` (e.g. `d6_s1_frame100.png`) with
//! grey masks `mask<N>.png`, paired by `N` within a scene folder.
//!
//! For a frame in folder `F` (relative path `R` under SRC), the mask `mask<N>.png` is looked up
//! in `F/`, `F/mask/`, `F/masks/`, then the mirrored tree `SRC/masks/R` (also with leading
//! components of `R` dropped, which covers Nano-U's `TinyAgri/<crop>/<scene>` +
//! `masks/<crop>/<scene>` arrangement); the first that exists wins. Sequence: the
//! `d<drive>_s<session>` prefix of the name, else the folder `R`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::source::{Annotation, Discovery, Item, name_of, stem_of, walk};
use crate::naming::{sequence_from_name, stem};

const FORMAT: &str = "tinyagri";

/// `N` of a `…frame<N>` stem (the digits right after the last `frame`).
pub fn frame_of(stem: &str) -> Option<u64> {
    let (_, tail) = stem.rsplit_once("frame")?;
    if tail.is_empty() || !tail.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    tail.parse().ok()
}

/// `N` of a `mask<N>` stem.
fn mask_number(stem: &str) -> Option<u64> {
    let tail = stem.strip_prefix("mask")?;
    (!tail.is_empty() && tail.bytes().all(|b| b.is_ascii_digit()))
        .then(|| tail.parse().ok())
        .flatten()
}

fn is_drive_session(s: &str) -> bool {
    let Some(rest) = s.strip_prefix('d') else {
        return false;
    };
    let Some((d, sess)) = rest.split_once("_s") else {
        return false;
    };
    !d.is_empty() && !sess.is_empty() && d.bytes().chain(sess.bytes()).all(|c| c.is_ascii_digit())
}

fn candidates(src: &Path, rel_dir: &Path) -> Vec<PathBuf> {
    let dir = src.join(rel_dir);
    let mut out = vec![dir.clone(), dir.join("mask"), dir.join("masks")];
    let parts: Vec<_> = rel_dir.iter().collect();
    for k in 0..=parts.len() {
        let suffix: PathBuf = parts[k..].iter().collect();
        for m in ["masks", "mask"] {
            out.push(src.join(m).join(&suffix));
        }
    }
    out
}

/// Scans `src` for TinyAgri frames and masks.
pub fn discover(src: &Path) -> Result<Discovery, FormatError> {
    let files = walk(src, FORMAT)?;
    let lower = |p: &Path| name_of(p).to_ascii_lowercase();
    let is_raster = |p: &Path| {
        [".png", ".jpg", ".jpeg"]
            .iter()
            .any(|e| lower(p).ends_with(e))
    };
    let masks: BTreeSet<PathBuf> = files
        .iter()
        .filter(|p| is_raster(p) && mask_number(&stem_of(p)).is_some())
        .cloned()
        .collect();
    let mut claimed: BTreeMap<PathBuf, PathBuf> = BTreeMap::new();
    let mut d = Discovery::default();
    for img in files.iter().filter(|p| is_raster(p) && !masks.contains(*p)) {
        let name = name_of(img);
        let Some(n) = frame_of(stem(&name)) else {
            continue;
        };
        let rel_dir = img
            .parent()
            .and_then(|p| p.strip_prefix(src).ok())
            .unwrap_or(Path::new(""))
            .to_path_buf();
        let found = candidates(src, &rel_dir)
            .into_iter()
            .map(|c| c.join(format!("mask{n}.png")))
            .find(|m| masks.contains(m));
        let Some(mask) = found else {
            d.images_without_annotation.push(img.clone());
            continue;
        };
        if let Some(prev) = claimed.insert(mask.clone(), img.clone()) {
            return Err(FormatError::NameClash {
                name: name_of(&mask),
                first: prev,
                second: img.clone(),
            });
        }
        let by_name = sequence_from_name(&name);
        let sequence = if is_drive_session(&by_name) {
            by_name
        } else if rel_dir.as_os_str().is_empty() {
            "default".to_string()
        } else {
            rel_dir
                .iter()
                .map(|c| c.to_string_lossy())
                .collect::<Vec<_>>()
                .join("/")
        };
        d.items.push(Item {
            image: img.clone(),
            annotation: Annotation::Binary(mask),
            sequence,
            frame: Some(n),
            stem: stem_of(img),
            split: None,
        });
    }
    d.annotations_without_image = masks
        .into_iter()
        .filter(|m| !claimed.contains_key(m))
        .collect();
    if d.items.is_empty() && d.images_without_annotation.is_empty() {
        return Err(FormatError::Layout {
            path: src.to_path_buf(),
            format: FORMAT,
            reason: "no …frame<N>.png images found".into(),
        });
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_tinyagri_convention() {
        assert_eq!(frame_of("d6_s1_frame100"), Some(100));
        assert_eq!(frame_of("frame7"), Some(7));
        assert_eq!(frame_of("d6_s1_frame"), None);
        assert_eq!(mask_number("mask100"), Some(100));
        assert_eq!(mask_number("mask_100"), None);
        assert!(is_drive_session("d6_s1"));
        assert!(!is_drive_session("frame"));
        assert!(!is_drive_session("d6_sx"));
    }
}
