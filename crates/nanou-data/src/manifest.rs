//! `split.json`: which split and sequence every file belongs to, with checksums.
//!
//! The manifest is the record of a split: it lets anyone verify that the same files went to
//! the same splits (sha256 of every image and mask) and it carries sequence ids that file
//! names may not encode.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::DataError;
use crate::split::{Split, assign_sequences};

/// Current manifest format version.
pub const MANIFEST_VERSION: u32 = 1;

/// One image/mask pair in the manifest. Paths are relative to the dataset root, with `/`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// The split the pair belongs to.
    pub split: Split,
    /// Sequence id.
    pub sequence: String,
    /// Image path relative to the root, e.g. `train/img/a.png`.
    pub image: String,
    /// Mask path relative to the root.
    pub mask: String,
    /// Lower-case hex sha256 of the image file.
    pub image_sha256: String,
    /// Lower-case hex sha256 of the mask file.
    pub mask_sha256: String,
}

/// The whole `split.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplitManifest {
    /// Format version ([`MANIFEST_VERSION`]).
    pub version: u32,
    /// Target train/val/test fractions of frames.
    pub ratios: [f64; 3],
    /// What produced the split (e.g. `nanou synth --seed 7 --preset garden`).
    pub generator: String,
    /// Every file, in split then natural frame order.
    pub files: Vec<ManifestEntry>,
}

impl SplitManifest {
    /// Reads and parses a manifest.
    pub fn read(path: &Path) -> Result<Self, DataError> {
        let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
        let m: SplitManifest = serde_json::from_str(&text)
            .map_err(|e| DataError::Manifest { path: path.to_path_buf(), reason: e.to_string() })?;
        if m.version != MANIFEST_VERSION {
            return Err(DataError::Manifest {
                path: path.to_path_buf(),
                reason: format!("version {} is not supported (expected {MANIFEST_VERSION})", m.version),
            });
        }
        Ok(m)
    }

    /// Writes the manifest as pretty JSON (atomically: a dataset's `split.json` says it is
    /// complete).
    pub fn write(&self, path: &Path) -> Result<(), DataError> {
        let text = serde_json::to_string_pretty(self).expect("manifest serializes");
        Ok(nanou_io::write_atomic(path, (text + "\n").as_bytes())?)
    }

    /// Sequence id of each image file name of `split` (file name → sequence).
    pub fn sequences_of(&self, split: Split) -> BTreeMap<String, String> {
        self.files
            .iter()
            .filter(|e| e.split == split)
            .map(|e| (e.image.rsplit('/').next().unwrap_or(&e.image).to_string(), e.sequence.clone()))
            .collect()
    }
}

/// Lower-case hex sha256 of a file's bytes.
pub fn sha256_file(path: &Path) -> Result<String, DataError> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    Ok(sha256_hex(&bytes))
}

/// Lower-case hex sha256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Assigns each file (given by its sequence id) to a split, whole sequences at a time.
/// Returns one split per input, in input order.
pub fn assign_files(sequences: &[&str], ratios: [f64; 3]) -> Vec<Split> {
    let mut sizes: BTreeMap<String, usize> = BTreeMap::new();
    for s in sequences {
        *sizes.entry(s.to_string()).or_default() += 1;
    }
    let by_seq = assign_sequences(&sizes, ratios);
    sequences.iter().map(|s| by_seq[*s]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn sha256_of_abc_is_the_fips_vector() {
        // FIPS 180-2 appendix B.1.
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    proptest! {
        #[test]
        fn no_sequence_lands_in_two_splits(
            files in proptest::collection::vec(0u8..25, 1..400),
        ) {
            // Files of random sequences, interleaved in arbitrary order.
            let names: Vec<String> = files.iter().map(|s| format!("seq_{s:03}")).collect();
            let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
            let splits = assign_files(&refs, crate::split::DEFAULT_RATIOS);
            let mut seen: BTreeMap<&str, Split> = BTreeMap::new();
            for (seq, sp) in refs.iter().zip(&splits) {
                if let Some(prev) = seen.insert(seq, *sp) {
                    prop_assert_eq!(prev, *sp, "sequence {} in two splits", seq);
                }
            }
            // And the result does not depend on file order.
            let mut rev = refs.clone();
            rev.reverse();
            let rev_splits = assign_files(&rev, crate::split::DEFAULT_RATIOS);
            for (seq, sp) in rev.iter().zip(&rev_splits) {
                prop_assert_eq!(seen[seq], *sp);
            }
        }
    }
}
