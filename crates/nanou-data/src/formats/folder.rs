//! Two parallel trees, `SRC/img/**` and `SRC/mask/**` (`images/`, `masks/` also accepted),
//! paired by relative path without extension: the generic `folder` format and BotanicGarden's
//! colour-mask mode. A source already split as `SRC/{train,val,test}/{img,mask}` (the layout
//! `--data` reads) is read split by split, and every pair keeps its given split.
//!
//! Sequence: a file in a subfolder belongs to that subfolder's path (`a/b/x.png` → `a/b`);
//! a top-level file's sequence comes from its name ([`crate::naming::sequence_from_name`]).

use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::source::{
    Annotation, Discovery, Item, index_by, is_image, name_of, rel_key, stem_of, walk,
};
use crate::naming::{frame_number, sequence_from_name};
use crate::split::Split;

fn pick_dir(src: &Path, names: [&str; 2], format: &'static str) -> Result<PathBuf, FormatError> {
    names
        .iter()
        .map(|n| src.join(n))
        .find(|p| p.is_dir())
        .ok_or_else(|| FormatError::Layout {
            path: src.to_path_buf(),
            format,
            reason: format!("expected a {}/ (or {}/) folder", names[0], names[1]),
        })
}

/// Sequence of a file at relative key `key` (see the module docs).
fn sequence_of(key: &str, name: &str) -> String {
    match key.rsplit_once('/') {
        Some((dir, _)) => dir.to_string(),
        None => sequence_from_name(name),
    }
}

/// Scans `src` as two parallel trees, or as one pair of trees per split folder when `src`
/// has `train/`, `val/` or `test/` and no top-level image tree; every mask becomes `kind(mask)`.
/// `by_name` forces sequences from file names even in subfolders (BotanicGarden's `seq_` token).
pub fn discover(
    src: &Path,
    format: &'static str,
    kind: fn(PathBuf) -> Annotation,
    by_name: bool,
) -> Result<Discovery, FormatError> {
    let given: Vec<Split> = Split::ALL.into_iter().filter(|s| src.join(s.dir_name()).is_dir()).collect();
    if given.is_empty() || pick_dir(src, ["img", "images"], format).is_ok() {
        return discover_trees(src, format, kind, by_name);
    }
    let mut all = Discovery::default();
    for split in given {
        let d = discover_trees(&src.join(split.dir_name()), format, kind, by_name)?;
        all.items.extend(d.items.into_iter().map(|item| Item { split: Some(split), ..item }));
        all.images_without_annotation.extend(d.images_without_annotation);
        all.annotations_without_image.extend(d.annotations_without_image);
    }
    Ok(all)
}

/// [`discover`] of one `img/` + `mask/` pair of trees.
fn discover_trees(
    src: &Path,
    format: &'static str,
    kind: fn(PathBuf) -> Annotation,
    by_name: bool,
) -> Result<Discovery, FormatError> {
    let img_root = pick_dir(src, ["img", "images"], format)?;
    let mask_root = pick_dir(src, ["mask", "masks"], format)?;
    let images: Vec<PathBuf> = walk(&img_root, format)?
        .into_iter()
        .filter(|p| is_image(&name_of(p)))
        .collect();
    let masks: Vec<PathBuf> = walk(&mask_root, format)?
        .into_iter()
        .filter(|p| is_image(&name_of(p)))
        .collect();
    let images = index_by(&images, |p| rel_key(&img_root, p))?;
    let masks = index_by(&masks, |p| rel_key(&mask_root, p))?;
    Ok(super::source::pair_indexes(
        images,
        masks,
        |key, image, mask| {
            let name = name_of(&image);
            Item {
                sequence: if by_name {
                    sequence_from_name(&name)
                } else {
                    sequence_of(key, &name)
                },
                frame: frame_number(&name),
                stem: stem_of(&image),
                image,
                annotation: kind(mask),
                split: None,
            }
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subfolders_are_sequences_top_level_files_use_their_names() {
        assert_eq!(sequence_of("walk/a_01", "a_01.png"), "walk");
        assert_eq!(sequence_of("x/y/a", "a.png"), "x/y");
        assert_eq!(sequence_of("d6_s1_frame3", "d6_s1_frame3.png"), "d6_s1");
    }
}
