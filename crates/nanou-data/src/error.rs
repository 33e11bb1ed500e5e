//! Errors of the data layer. Every variant names the file, folder or field at fault.

use std::path::PathBuf;

/// Anything that can go wrong while reading, splitting or writing a dataset.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A folder the canonical layout requires does not exist.
    #[error("missing folder {path} (expected the layout ROOT/{{train,val,test}}/{{img,mask}})")]
    MissingDir {
        /// The folder that was expected.
        path: PathBuf,
    },
    /// A folder holds no image files.
    #[error("folder {path} holds no image files (.png, .jpg, .jpeg)")]
    EmptyDir {
        /// The empty folder.
        path: PathBuf,
    },
    /// Images without a mask, or masks without an image (paired by basename without extension).
    #[error(
        "unpaired files in {dir}: images without mask [{}]; masks without image [{}]",
        images_without_mask.join(", "),
        masks_without_image.join(", ")
    )]
    Unpaired {
        /// The split folder (`ROOT/<split>`).
        dir: PathBuf,
        /// Image file names that have no mask.
        images_without_mask: Vec<String>,
        /// Mask file names that have no image.
        masks_without_image: Vec<String>,
    },
    /// Two files share a basename within one folder (e.g. `a.png` and `a.jpg`).
    #[error("ambiguous pairing in {dir}: {first} and {second} share the basename")]
    DuplicateBasename {
        /// The folder holding both files.
        dir: PathBuf,
        /// One file name.
        first: String,
        /// The other file name.
        second: String,
    },
    /// An image and its mask differ in size.
    #[error("size mismatch: image {image} is {image_w}x{image_h} but mask {mask} is {mask_w}x{mask_h}")]
    SizeMismatch {
        /// The image file.
        image: PathBuf,
        /// The mask file.
        mask: PathBuf,
        /// Image width.
        image_w: u32,
        /// Image height.
        image_h: u32,
        /// Mask width.
        mask_w: u32,
        /// Mask height.
        mask_h: u32,
    },
    /// An image file could not be decoded (corrupt or unsupported).
    #[error("cannot decode image {path}: {source}")]
    Decode {
        /// The file that failed.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// A file's content matches no image format.
    #[error("{path} is not an image: its content matches no known format (PNG, JPEG, TIFF)")]
    NotAnImage {
        /// The file.
        path: PathBuf,
    },
    /// An image file could not be encoded.
    #[error("cannot encode image {path}: {source}")]
    Encode {
        /// The file being written.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// Under `LoadOptions::strict`, a mask holds values other than {0, 255} (or {0, 1}).
    #[error("mask {path} is not binary: {count} pixels are neither 0 nor 255 (strict mode)")]
    NonBinaryMask {
        /// The mask file.
        path: PathBuf,
        /// Number of offending pixels.
        count: u64,
    },
    /// `split.json` is malformed or disagrees with the files on disk.
    #[error("split manifest {path}: {reason}")]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A size or count exceeds its limit in [`crate::limits`].
    #[error("{what}: {value} exceeds the limit of {limit}")]
    Limit {
        /// The flag, field or file.
        what: String,
        /// The offending value.
        value: String,
        /// The limit.
        limit: String,
    },
    /// A parameter is out of its valid range.
    #[error("invalid {field}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// An output could not be written safely (see nanou-io).
    #[error(transparent)]
    Output(#[from] nanou_io::Error),
}

impl DataError {
    /// Wraps an I/O error with the path it concerns.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }
}
