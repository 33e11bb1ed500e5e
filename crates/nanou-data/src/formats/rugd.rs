//! RUGD: `SRC/RUGD_frames-with-annotations/<scene>/*.png` with colour annotations of the same
//! file name in `SRC/RUGD_annotations/<scene>/`. The scene folder is the sequence.

use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::source::{
    Annotation, Discovery, Item, index_by, is_image, name_of, pair_indexes, rel_key, stem_of, walk,
};
use crate::naming::frame_number;

const FORMAT: &str = "rugd";
/// Frames folder of the official archive.
pub const FRAMES_DIR: &str = "RUGD_frames-with-annotations";
/// Annotations folder of the official archive.
pub const ANNOTATIONS_DIR: &str = "RUGD_annotations";

fn images_under(root: &Path) -> Result<Vec<PathBuf>, FormatError> {
    Ok(walk(root, FORMAT)?
        .into_iter()
        .filter(|p| is_image(&name_of(p)))
        .collect())
}

/// Scans the official RUGD layout.
pub fn discover(src: &Path) -> Result<Discovery, FormatError> {
    let (frames, annos) = (src.join(FRAMES_DIR), src.join(ANNOTATIONS_DIR));
    let images = index_by(&images_under(&frames)?, |p| rel_key(&frames, p))?;
    let masks = index_by(&images_under(&annos)?, |p| rel_key(&annos, p))?;
    Ok(pair_indexes(images, masks, |key, image, mask| {
        let scene = key
            .rsplit_once('/')
            .map_or("default", |(d, _)| d)
            .to_string();
        Item {
            sequence: scene,
            frame: frame_number(&name_of(&image)),
            stem: stem_of(&image),
            image,
            annotation: Annotation::RugdColour(mask),
            split: None,
        }
    }))
}
