//! What a source dataset is made of once discovered: image + annotation pairs with sequence
//! ids and frame numbers, plus whatever could not be paired.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::FormatError;
use crate::naming::stem;
use crate::split::Split;

/// How one image is annotated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Annotation {
    /// A LabelMe JSON file (classes by name).
    LabelMe(PathBuf),
    /// An RGB mask where given colours are road, all else not (BotanicGarden colour masks).
    RoadColour(PathBuf),
    /// An RGB mask coded with the RUGD colour table.
    RugdColour(PathBuf),
    /// A single-channel mask of RELLIS-3D ids.
    RellisId(PathBuf),
    /// A grey mask already binary ({0,255}, or {0,1} with 255 ignore).
    Binary(PathBuf),
}

impl Annotation {
    /// The annotation file.
    pub fn path(&self) -> &Path {
        match self {
            Annotation::LabelMe(p)
            | Annotation::RoadColour(p)
            | Annotation::RugdColour(p)
            | Annotation::RellisId(p)
            | Annotation::Binary(p) => p,
        }
    }
}

/// One image with its annotation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Item {
    /// The image file.
    pub image: PathBuf,
    /// Its annotation.
    pub annotation: Annotation,
    /// Sequence id (whole sequences go to one split).
    pub sequence: String,
    /// Frame number within the sequence, for the natural order.
    pub frame: Option<u64>,
    /// The image's file stem (the output name unless two sequences share it).
    pub stem: String,
    /// The split the source's own layout puts it in (`None`: assigned by sequence).
    pub split: Option<Split>,
}

/// The result of scanning a source folder.
#[derive(Debug, Default)]
pub struct Discovery {
    /// Paired images.
    pub items: Vec<Item>,
    /// Images that have no annotation.
    pub images_without_annotation: Vec<PathBuf>,
    /// Annotations that have no image.
    pub annotations_without_image: Vec<PathBuf>,
}

/// File extensions read as images (TIFF for BotanicGarden's raw frames).
const IMAGE_EXTS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "bmp"];

/// True for a file name with an image extension (hidden files excluded).
pub fn is_image(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    !name.starts_with('.')
        && lower
            .rsplit_once('.')
            .is_some_and(|(_, e)| IMAGE_EXTS.contains(&e))
}

/// All files under `dir`, recursively, sorted by path. A missing folder is a layout error.
pub fn walk(dir: &Path, format: &'static str) -> Result<Vec<PathBuf>, FormatError> {
    if !dir.is_dir() {
        return Err(FormatError::Layout {
            path: dir.to_path_buf(),
            format,
            reason: "folder not found".into(),
        });
    }
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).map_err(|e| FormatError::io(&d, e))? {
            let entry = entry.map_err(|e| FormatError::io(&d, e))?;
            let p = entry.path();
            let ft = entry.file_type().map_err(|e| FormatError::io(&p, e))?;
            if ft.is_dir() {
                stack.push(p);
            } else if ft.is_file() {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The file name of a path as a string.
pub fn name_of(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// The stem of a path's file name.
pub fn stem_of(p: &Path) -> String {
    stem(&name_of(p)).to_string()
}

/// `p` relative to `root`, `/`-separated, without the file's extension (the pairing key of
/// two parallel trees).
pub fn rel_key(root: &Path, p: &Path) -> String {
    let rel = p.strip_prefix(root).unwrap_or(p);
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    if let Some(last) = parts.last_mut() {
        *last = stem(last).to_string();
    }
    parts.join("/")
}

/// Indexes files by a key; a key seen twice is a clash naming both files.
pub fn index_by(
    files: &[PathBuf],
    key: impl Fn(&Path) -> String,
) -> Result<BTreeMap<String, PathBuf>, FormatError> {
    let mut map: BTreeMap<String, PathBuf> = BTreeMap::new();
    for f in files {
        let k = key(f);
        if let Some(prev) = map.insert(k.clone(), f.clone()) {
            return Err(FormatError::NameClash {
                name: k,
                first: prev,
                second: f.clone(),
            });
        }
    }
    Ok(map)
}

/// Pairs two indexes on equal keys; `make` builds the item of each pair.
pub fn pair_indexes(
    images: BTreeMap<String, PathBuf>,
    mut annotations: BTreeMap<String, PathBuf>,
    mut make: impl FnMut(&str, PathBuf, PathBuf) -> Item,
) -> Discovery {
    let mut d = Discovery::default();
    for (k, img) in images {
        match annotations.remove(&k) {
            Some(a) => d.items.push(make(&k, img, a)),
            None => d.images_without_annotation.push(img),
        }
    }
    d.annotations_without_image = annotations.into_values().collect();
    d
}
