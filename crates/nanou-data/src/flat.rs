//! Turning a flat folder (`SRC/img`, `SRC/mask`) into the canonical split layout.

use std::path::Path;

use crate::error::DataError;
use crate::layout::{IMG_DIR, MANIFEST_FILE, MASK_DIR, file_name, pair_folders};
use crate::manifest::{MANIFEST_VERSION, ManifestEntry, SplitManifest, assign_files, sha256_file};
use crate::naming::{frame_order, sequence_from_name};
use crate::split::Split;

fn copy(from: &Path, to: &Path) -> Result<(), DataError> {
    std::fs::copy(from, to).map(|_| ()).map_err(|e| DataError::io(to, e))
}

/// Splits the pairs of `src/img` + `src/mask` by whole sequences (from file names) into
/// `dst/{train,val,test}/{img,mask}`, copying files, and writes `dst/split.json`.
///
/// `dst` must be absent or empty; it appears whole or not at all. Deterministic: the same
/// files give the same split.
pub fn split_flat_folder(src: &Path, target: &Path, ratios: [f64; 3]) -> Result<SplitManifest, DataError> {
    if ratios.iter().any(|r| !(0.0..=1.0).contains(r)) || ratios.iter().sum::<f64>() <= 0.0 {
        return Err(DataError::InvalidParameter { field: "ratios", reason: format!("{ratios:?}") });
    }
    let staged = nanou_io::StagedDir::new(target, nanou_io::IfOccupied::Refuse)?;
    let dst = staged.path();
    let pairs = pair_folders(src, &src.join(IMG_DIR), &src.join(MASK_DIR))?;
    let seqs: Vec<String> = pairs.iter().map(|p| sequence_from_name(&p.name())).collect();
    let mut order: Vec<usize> = (0..pairs.len()).collect();
    order.sort_by(|&a, &b| frame_order(&seqs[a], &pairs[a].name(), &seqs[b], &pairs[b].name()));
    let seq_refs: Vec<&str> = seqs.iter().map(String::as_str).collect();
    let splits = assign_files(&seq_refs, ratios);
    for sp in Split::ALL {
        for sub in [IMG_DIR, MASK_DIR] {
            let d = dst.join(sp.dir_name()).join(sub);
            std::fs::create_dir_all(&d).map_err(|e| DataError::io(&d, e))?;
        }
    }
    let mut files = Vec::with_capacity(pairs.len());
    for &i in &order {
        let p = &pairs[i];
        let sp = splits[i];
        let image = format!("{}/{IMG_DIR}/{}", sp.dir_name(), file_name(&p.image));
        let mask = format!("{}/{MASK_DIR}/{}", sp.dir_name(), file_name(&p.mask));
        copy(&p.image, &dst.join(&image))?;
        copy(&p.mask, &dst.join(&mask))?;
        files.push(ManifestEntry {
            split: sp,
            sequence: seqs[i].clone(),
            image_sha256: sha256_file(&p.image)?,
            mask_sha256: sha256_file(&p.mask)?,
            image,
            mask,
        });
    }
    files.sort_by_key(|e| e.split);
    let manifest = SplitManifest {
        version: MANIFEST_VERSION,
        ratios,
        generator: format!("split_flat_folder {}", src.display()),
        files,
    };
    manifest.write(&dst.join(MANIFEST_FILE))?;
    staged.publish()?;
    Ok(manifest)
}
