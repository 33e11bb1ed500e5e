//! Errors of `prepare`: every variant names the file, class or option at fault.

use std::path::PathBuf;

use crate::error::DataError;

/// Anything that can go wrong while converting a source dataset.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// A data-layer error (I/O, decoding, encoding, manifest).
    #[error(transparent)]
    Data(#[from] DataError),
    /// The source folder does not have the official layout of the format.
    #[error("{path}: not a {format} source: {reason}")]
    Layout {
        /// The folder or file examined.
        path: PathBuf,
        /// The format expected.
        format: &'static str,
        /// What is missing or unexpected.
        reason: String,
    },
    /// A LabelMe JSON file is malformed.
    #[error("LabelMe file {path}: {reason}")]
    LabelMe {
        /// The JSON file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A class-map file or preset is malformed or names classes the format does not have.
    #[error("class map {source_name}: {reason}")]
    ClassMap {
        /// The file, or `preset <name>`.
        source_name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Source masks hold classes (names, colours or ids) that the class map does not list.
    #[error(
        "{pixels} pixels in {files} file(s) have classes the map does not list: {}; \
         add them to the map (or its `unlisted` rule), or pass --lenient to mark them ignore",
        examples.join("; ")
    )]
    UnknownClasses {
        /// Total offending pixels (for LabelMe: pixels of the offending shapes).
        pixels: u64,
        /// Files with at least one offending pixel.
        files: usize,
        /// Up to a few `class (count) in file` examples.
        examples: Vec<String>,
    },
    /// Images without an annotation (or annotations without an image).
    #[error(
        "{count} {what}, e.g. {}; pass --lenient to skip them",
        examples.join(", ")
    )]
    Unmatched {
        /// How many.
        count: usize,
        /// `image(s) without annotation` or `annotation(s) without image`.
        what: &'static str,
        /// Up to a few file names.
        examples: Vec<String>,
    },
    /// Something only a warning by default, turned into an error by `--strict`.
    #[error("{0} (strict mode)")]
    Strict(String),
    /// Two source files would land on the same output name.
    #[error("output name {name} would be written twice: {first} and {second}")]
    NameClash {
        /// The output stem.
        name: String,
        /// One source file.
        first: PathBuf,
        /// The other source file.
        second: PathBuf,
    },
    /// No pixel of any mask matched a requested road colour: most likely the wrong colour.
    #[error(
        "no mask pixel has the road colour(s) {wanted}; most frequent colours: {}",
        frequent.join(", ")
    )]
    ColourNeverSeen {
        /// The requested colours.
        wanted: String,
        /// The most frequent colours found, with counts.
        frequent: Vec<String>,
    },
    /// The output folder exists and is not empty (and `--force` was not given).
    #[error("output {path} exists and is not empty; pass --force to move it aside (to OUT.old-<time>) and write a new one")]
    OutputExists {
        /// The output folder.
        path: PathBuf,
    },
    /// An option is invalid for this format or out of range.
    #[error("invalid {field}: {reason}")]
    InvalidOption {
        /// The option's name.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

impl FormatError {
    /// Wraps an I/O error with the path it concerns.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Data(DataError::Io {
            path: path.into(),
            source,
        })
    }
}
