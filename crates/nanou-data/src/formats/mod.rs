//! Real dataset formats → the canonical layout (`nanou prepare`).
//!
//! Each source format is discovered in its official on-disk layout (see the format modules),
//! its annotations are turned into binary traversability labels through a [`ClassMap`] (data,
//! not code: presets in `presets/maps/`), and the result is written as
//! `OUT/{train,val,test}/{img,mask}` plus `split.json` (whole sequences per split, the
//! crate's [`crate::assign_files`]) and `prepare.json` (what was done, counts, warnings).
//!
//! Masks are grey PNGs: 0 = not traversable, 255 = traversable. Pixels the map sends to
//! *ignore* are written as [`PrepareOptions::ignore_value`] when given (load them with
//! `LoadOptions::ignore_value` set to it), else as 0 (the loader's defaults have no ignore).
//!
//! Strictness: unknown classes and unpaired files are errors unless `lenient` (then counted
//! warnings: unknown pixels become ignore, unpaired files are skipped). Non-binary grey masks
//! and skipped LabelMe shapes are counted warnings unless `strict` (then errors).
//!
//! ```no_run
//! use nanou_data::formats::{Format, PrepareOptions, prepare};
//! let opts = PrepareOptions::new(Format::Rugd);
//! let summary = prepare("raw/RUGD".as_ref(), "data/rugd".as_ref(), &opts, &|| {})?;
//! println!("{summary}");
//! # Ok::<(), nanou_data::formats::FormatError>(())
//! ```

pub mod botanic;
pub mod classmap;
pub mod convert;
pub mod error;
pub mod folder;
pub mod labelme;
pub mod options;
pub mod plan;
pub mod raster;
pub mod rellis;
pub mod rugd;
pub mod source;
pub mod tables;
pub mod tinyagri;

use std::path::Path;

pub use classmap::{ClassMap, Target};
pub use error::FormatError;
pub use options::{Format, MapChoice, PrepareOptions, parse_rgb, parse_size};
pub use plan::{Plan, PrepareSummary};

/// Discovers `src`, converts every pair and writes `out` atomically (see the module docs).
/// `on_item` is called once per converted image.
pub fn prepare(
    src: &Path,
    out: &Path,
    opts: &PrepareOptions,
    on_item: &(dyn Fn() + Sync),
) -> Result<PrepareSummary, FormatError> {
    Plan::new(src, opts)?.execute(out, on_item)
}
