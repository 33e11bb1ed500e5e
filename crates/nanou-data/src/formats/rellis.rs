//! RELLIS-3D: `SRC/Rellis-3D/<seq>/pylon_camera_node/*.jpg` with id masks of the same stem in
//! `<seq>/pylon_camera_node_label_id/*.png` (SRC may also be the `Rellis-3D` folder itself).
//! The `<seq>` folder (`00000`…`00004`) is the sequence; names like
//! `frame000104-1581624663_049` give frame 104.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::source::{Annotation, Discovery, Item, is_image, name_of, pair_indexes, stem_of};

const FORMAT: &str = "rellis";
/// Camera image folder inside a sequence.
pub const IMAGE_DIR: &str = "pylon_camera_node";
/// Id-mask folder inside a sequence.
pub const ID_DIR: &str = "pylon_camera_node_label_id";

/// The frame number of a RELLIS file stem: the digits after a leading `frame`.
pub fn rellis_frame(stem: &str) -> Option<u64> {
    let digits: String = stem
        .strip_prefix("frame")?
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

fn files_in(dir: &Path) -> Result<Vec<PathBuf>, FormatError> {
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| FormatError::io(dir, e))? {
        let p = e.map_err(|e| FormatError::io(dir, e))?.path();
        if p.is_file() && is_image(&name_of(&p)) {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

/// Scans the official RELLIS-3D image layout.
pub fn discover(src: &Path) -> Result<Discovery, FormatError> {
    let root = if src.join("Rellis-3D").is_dir() {
        src.join("Rellis-3D")
    } else {
        src.to_path_buf()
    };
    let mut seqs: Vec<PathBuf> = std::fs::read_dir(&root)
        .map_err(|e| FormatError::io(&root, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join(IMAGE_DIR).is_dir())
        .collect();
    seqs.sort();
    if seqs.is_empty() {
        return Err(FormatError::Layout {
            path: root,
            format: FORMAT,
            reason: format!(
                "no <seq>/{IMAGE_DIR}/ folders (expected Rellis-3D/<seq>/{IMAGE_DIR}/*.jpg)"
            ),
        });
    }
    let mut all = Discovery::default();
    for seq_dir in seqs {
        let seq = name_of(&seq_dir);
        let index = |dir: PathBuf| -> Result<BTreeMap<String, PathBuf>, FormatError> {
            super::source::index_by(&files_in(&dir)?, stem_of)
        };
        let images = index(seq_dir.join(IMAGE_DIR))?;
        let masks = index(seq_dir.join(ID_DIR))?;
        let d = pair_indexes(images, masks, |stem, image, mask| Item {
            sequence: seq.clone(),
            frame: rellis_frame(stem),
            stem: stem.to_string(),
            image,
            annotation: Annotation::RellisId(mask),
            split: None,
        });
        all.items.extend(d.items);
        all.images_without_annotation
            .extend(d.images_without_annotation);
        all.annotations_without_image
            .extend(d.annotations_without_image);
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    #[test]
    fn frame_numbers_follow_the_frame_prefix() {
        assert_eq!(super::rellis_frame("frame000104-1581624663_049"), Some(104));
        assert_eq!(super::rellis_frame("img_3"), None);
    }
}
