//! BotanicGarden: LabelMe JSON next to (or anywhere under SRC alongside) the frames, paired by
//! file stem; or, with road colours given, RGB colour masks in `SRC/{img,mask}` (see
//! [`super::folder`]).
//!
//! Frame names look like `img_c54d7a_22290063136_seq_000000_000301.tif`: the sequence is the
//! `seq_<digits>` token, the frame the trailing integer (numeric order).

use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::source::{
    Annotation, Discovery, Item, index_by, is_image, name_of, pair_indexes, stem_of, walk,
};
use crate::naming::{frame_number, sequence_from_name};

const FORMAT: &str = "botanic-garden";

/// Scans `src` for frames and their LabelMe files.
pub fn discover_labelme(src: &Path) -> Result<Discovery, FormatError> {
    let files = walk(src, FORMAT)?;
    let jsons: Vec<PathBuf> = files
        .iter()
        .filter(|p| {
            p.extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        })
        .cloned()
        .collect();
    let images: Vec<PathBuf> = files
        .into_iter()
        .filter(|p| is_image(&name_of(p)))
        .collect();
    if jsons.is_empty() {
        return Err(FormatError::Layout {
            path: src.to_path_buf(),
            format: FORMAT,
            reason: "no LabelMe .json files (for colour masks pass --road-color)".into(),
        });
    }
    let images = index_by(&images, stem_of)?;
    let jsons = index_by(&jsons, stem_of)?;
    Ok(pair_indexes(images, jsons, |stem, image, json| {
        let name = name_of(&image);
        Item {
            sequence: sequence_from_name(&name),
            frame: frame_number(&name),
            stem: stem.to_string(),
            image,
            annotation: Annotation::LabelMe(json),
            split: None,
        }
    }))
}

/// Scans `src/{img,mask}` for frames and their colour masks.
pub fn discover_colour(src: &Path) -> Result<Discovery, FormatError> {
    super::folder::discover(src, FORMAT, Annotation::RoadColour, true)
}
