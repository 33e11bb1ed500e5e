//! The canonical on-disk layout `ROOT/{train,val,test}/{img,mask}` and image/mask pairing.
//!
//! Images and masks pair by basename without extension, so `a.jpg` pairs with `a.png`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::DataError;
use crate::naming::stem;

/// Image folder name inside a split folder.
pub const IMG_DIR: &str = "img";
/// Mask folder name inside a split folder.
pub const MASK_DIR: &str = "mask";
/// The split manifest's file name at the dataset root.
pub const MANIFEST_FILE: &str = "split.json";

/// An image file and its mask, both as paths.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pair {
    /// The image file.
    pub image: PathBuf,
    /// The mask file.
    pub mask: PathBuf,
}

impl Pair {
    /// The image's file name (the sample's name).
    pub fn name(&self) -> String {
        file_name(&self.image)
    }
}

/// Whether `dir` is the image or mask folder of a dataset (`img/` beside `mask/`, in a split
/// folder or at a flat root): files written into it would be read as samples, or break the
/// pairing of the ones there.
pub fn is_sample_folder(dir: &Path) -> bool {
    let Ok(dir) = dir.canonicalize() else { return false };
    let (Some(name), Some(parent)) = (dir.file_name(), dir.parent()) else { return false };
    let sibling = match name.to_str() {
        Some(IMG_DIR) => MASK_DIR,
        Some(MASK_DIR) => IMG_DIR,
        _ => return false,
    };
    parent.join(sibling).is_dir()
}

pub(crate) fn file_name(p: &Path) -> String {
    p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

fn is_image_name(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    [".png", ".jpg", ".jpeg"].iter().any(|e| lower.ends_with(e)) && !name.starts_with('.')
}

/// Image file names in `dir` (sorted). Missing folder and no images are errors.
pub fn list_images(dir: &Path) -> Result<Vec<String>, DataError> {
    if !dir.is_dir() {
        return Err(DataError::MissingDir { path: dir.to_path_buf() });
    }
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| DataError::io(dir, e))? {
        let entry = entry.map_err(|e| DataError::io(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_image_name(&name) && entry.path().is_file() {
            names.push(name);
        }
    }
    if names.is_empty() {
        return Err(DataError::EmptyDir { path: dir.to_path_buf() });
    }
    names.sort();
    Ok(names)
}

fn by_stem(dir: &Path, names: Vec<String>) -> Result<BTreeMap<String, String>, DataError> {
    let mut map = BTreeMap::new();
    for n in names {
        if let Some(prev) = map.insert(stem(&n).to_string(), n.clone()) {
            return Err(DataError::DuplicateBasename { dir: dir.to_path_buf(), first: prev, second: n });
        }
    }
    Ok(map)
}

/// Pairs the images of `img_dir` with the masks of `mask_dir`; any unpaired file is an error
/// that names all of them. `context` is the folder named in that error.
pub fn pair_folders(context: &Path, img_dir: &Path, mask_dir: &Path) -> Result<Vec<Pair>, DataError> {
    let images = by_stem(img_dir, list_images(img_dir)?)?;
    let masks = by_stem(mask_dir, list_images(mask_dir)?)?;
    let images_without_mask: Vec<String> =
        images.iter().filter(|(s, _)| !masks.contains_key(*s)).map(|(_, n)| n.clone()).collect();
    let masks_without_image: Vec<String> =
        masks.iter().filter(|(s, _)| !images.contains_key(*s)).map(|(_, n)| n.clone()).collect();
    if !images_without_mask.is_empty() || !masks_without_image.is_empty() {
        return Err(DataError::Unpaired { dir: context.to_path_buf(), images_without_mask, masks_without_image });
    }
    Ok(images
        .iter()
        .map(|(s, img)| Pair { image: img_dir.join(img), mask: mask_dir.join(&masks[s]) })
        .collect())
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_folders_are_img_and_mask_side_by_side() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path();
        for d in ["split/train/img", "split/train/mask", "flat/img", "flat/mask", "lone/img", "split/train/preds"] {
            std::fs::create_dir_all(root.join(d)).unwrap();
        }
        for yes in ["split/train/img", "split/train/mask", "flat/img", "flat/mask", "split/train/img/../mask"] {
            assert!(is_sample_folder(&root.join(yes)), "{yes}");
        }
        // A lone `img/`, a folder beside the pair, a split folder and a missing folder are not.
        for no in ["lone/img", "split/train/preds", "split/train", "split/val/img"] {
            assert!(!is_sample_folder(&root.join(no)), "{no}");
        }
    }
}
