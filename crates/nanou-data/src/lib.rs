//! nanou-data: datasets, the one preprocessing path, splits, augmentation, synthetic terrain.
//!
//! # Public API
//! * [`INPUT_H`]×[`INPUT_W`] = 60×80: the network input size.
//! * [`Split`] (`train`/`val`/`test` folders), [`Sample`] (normalized HWC floats + labels
//!   0/1/255), [`Dataset::open`]`(root, split, &LoadOptions)`, [`LoadOptions`] (`strict`, …).
//! * [`preprocess`]: the ONE resize + normalize + quantize path (area average when shrinking,
//!   bilinear when enlarging, all-integer; masks by majority vote / nearest;
//!   `x = (rgb/255 − 0.5)/0.5`; INT8 via `nanou_kernels::input::quantize_rgb8`).
//! * [`Augment`]: flip and ±20° rotation jointly on image and mask, photometric jitter.
//! * [`split_flat_folder`], [`assign_files`], [`SplitManifest`]: sequence-aware 70/20/10
//!   splits recorded in `split.json` with sha256 of every file.
//! * [`synth`]: procedural terrain (presets `garden`, `field`) in the canonical layout.
//! * [`folds::grouped_k_fold`]: grouped K-fold over sequences with an early-stopping subset;
//!   [`fold_datasets::write_folds`] writes each fold as a dataset (train / val = early stop /
//!   test = scored) of links to the source frames.
//! * [`image_file::read_image`]: the one way any verb reads an image file (by content).
//! * [`limits`]: bounds on sizes and counts, checked before allocating.
//! * [`ignore_value`]: the ignore value `prepare.json` declares, which [`Dataset::open`] honours.
//!
//! # On-disk layout
//! `ROOT/{train,val,test}/{img,mask}/` with images (PNG/JPEG) and grey masks paired by basename
//! (`a.jpg` ↔ `a.png`); optional `ROOT/split.json`. Masks: `{0,255}` (255 = traversable) or
//! labels `{0,1,255}` (255 = ignore); other values are thresholded at 128 with a counted
//! warning, or rejected under `LoadOptions::strict`.

pub mod augment;
pub mod colour_baseline;
pub mod dataset;
pub mod error;
pub mod flat;
pub mod folds;
pub mod fold_datasets;
pub mod formats;
pub mod ignore_value;
pub mod image_file;
pub mod layout;
pub mod limits;
pub mod manifest;
pub mod mask;
pub mod naming;
pub mod preprocess;
pub mod split;
pub mod synth;

pub use augment::Augment;
pub use dataset::{Dataset, LoadOptions, Sample};
pub use error::DataError;
pub use flat::split_flat_folder;
pub use manifest::{ManifestEntry, SplitManifest, assign_files};
pub use mask::IGNORE;
pub use split::{DEFAULT_RATIOS, Split, assign_sequences};

/// The network input size, from the model contract.
pub use nanou_tflite::contract::{INPUT_H, INPUT_W};
