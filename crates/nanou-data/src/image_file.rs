//! The one way nanou reads an image file: `train`, `eval`, `cv`, `predict`, `run --image` and
//! `prepare` all come here, so one file is accepted or refused the same way by every verb.
//!
//! **Rule: the content decides.** The format is detected from the file's first bytes (PNG,
//! JPEG, TIFF), as PIL, OpenCV and TensorFlow's `decode_image` do; the extension is never used
//! to pick a decoder. A file whose extension names another format (JPEG bytes in `a.png`) is
//! decoded by its content, and the disagreement is reported ([`ImageFile::mismatch`]) rather
//! than silent: `prepare` counts it as a warning and names its copy by the content's format,
//! the dataset loader and `predict`/`run` print a warning. Content that matches no known
//! format is an error, as is a file that does not decode completely (a truncated PNG), and an
//! image over [`crate::limits`] is refused from its header, before any pixel is allocated.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageFormat, ImageReader, Limits};

use crate::error::DataError;
use crate::limits::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, check_image_size};
use crate::preprocess::resize_rgb;

/// A decoded image file.
#[derive(Debug)]
pub struct ImageFile {
    /// The pixels.
    pub image: DynamicImage,
    /// The format of the content.
    pub format: ImageFormat,
    /// The file's bytes, as read.
    pub bytes: Vec<u8>,
    /// The format the extension names, where it names another one than the content's.
    pub extension_format: Option<ImageFormat>,
}

impl ImageFile {
    /// "`a.png` holds JPEG data; decoded as JPEG" where extension and content disagree.
    pub fn mismatch(&self, path: &Path) -> Option<String> {
        self.extension_format.map(|ext| {
            format!("{} holds {:?} data, not {ext:?}; decoded as {:?}", path.display(), self.format, self.format)
        })
    }

    /// The extension a copy of this file gets: the file's own if it agrees with the content,
    /// else the content format's usual one.
    pub fn extension(&self, path: &Path) -> String {
        match (self.extension_format, path.extension()) {
            (None, Some(e)) => e.to_string_lossy().to_ascii_lowercase(),
            _ => self.format.extensions_str().first().copied().unwrap_or("bin").to_string(),
        }
    }
}

/// Reads and decodes `path` by its content (see the module docs).
pub fn read_image(path: &Path) -> Result<ImageFile, DataError> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    let format = image::guess_format(&bytes).map_err(|_| DataError::NotAnImage { path: path.to_path_buf() })?;
    let decode_error = |source| DataError::Decode { path: path.to_path_buf(), source };
    let (w, h) = ImageReader::with_format(Cursor::new(&bytes[..]), format).into_dimensions().map_err(decode_error)?;
    check_image_size(&path.display().to_string(), w as usize, h as usize)?;
    let mut reader = ImageReader::with_format(Cursor::new(&bytes[..]), format);
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE as u32);
    limits.max_image_height = Some(MAX_IMAGE_SIDE as u32);
    // Up to 16-bit RGBA (8 bytes a pixel) while decoding.
    limits.max_alloc = Some(MAX_IMAGE_PIXELS as u64 * 8);
    reader.limits(limits);
    let image = reader.decode().map_err(decode_error)?;
    let extension_format = ImageFormat::from_path(path).ok().filter(|&e| e != format);
    Ok(ImageFile { image, format, bytes, extension_format })
}

/// [`read_image`] as RGB8 resized to `out_w`×`out_h` by the one resize path, with the
/// extension warning if there is one.
pub fn read_rgb_resized(path: &Path, out_w: usize, out_h: usize) -> Result<(Vec<u8>, Option<String>), DataError> {
    let file = read_image(path)?;
    let note = file.mismatch(path);
    let rgb = file.image.to_rgb8();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    Ok((resize_rgb(rgb.as_raw(), w, h, out_w, out_h), note))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb([x as u8, y as u8, 7]));
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png).unwrap();
        out
    }

    fn jpeg(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([90, 120, 30]));
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Jpeg).unwrap();
        out
    }

    #[test]
    fn content_decides_and_a_disagreeing_extension_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let (p, j, k) = (dir.path().join("a.png"), dir.path().join("b.png"), dir.path().join("c.jpeg"));
        std::fs::write(&p, png(5, 3)).unwrap();
        std::fs::write(&j, jpeg(4, 2)).unwrap();
        std::fs::write(&k, jpeg(4, 2)).unwrap();
        let a = read_image(&p).unwrap();
        assert_eq!((a.format, a.image.width(), a.image.height(), a.mismatch(&p), a.extension(&p)), (ImageFormat::Png, 5, 3, None, "png".into()));
        let b = read_image(&j).unwrap();
        assert_eq!((b.format, b.image.width(), b.extension(&j)), (ImageFormat::Jpeg, 4, "jpg".into()));
        let note = b.mismatch(&j).unwrap();
        assert!(note.contains("b.png") && note.contains("Jpeg"), "{note}");
        let c = read_image(&k).unwrap();
        assert_eq!((c.mismatch(&k), c.extension(&k)), (None, "jpeg".into()));
    }

    /// A PNG cut anywhere after its signature, and bytes of no image format, are errors that
    /// name the file.
    #[test]
    fn truncated_and_unknown_content_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        let full = png(16, 16);
        for len in [0, 4, 8, 20, 40, full.len() / 2, full.len() - 13] {
            std::fs::write(&path, &full[..len]).unwrap();
            let e = read_image(&path).unwrap_err().to_string();
            assert!(e.contains("t.png"), "{len}: {e}");
        }
        std::fs::write(&path, b"hello, not an image at all").unwrap();
        let e = read_image(&path).unwrap_err().to_string();
        assert!(e.contains("t.png") && e.contains("not an image"), "{e}");
    }

    /// CRC-32 (ISO-HDLC, as PNG chunks use), bitwise.
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 { (c >> 1) ^ 0xedb8_8320 } else { c >> 1 };
            }
        }
        !c
    }

    /// A valid header claiming a 100000×100000 image is refused by the limit, from the header.
    #[test]
    fn huge_headers_are_refused_before_decoding() {
        let mut bytes = png(1, 1);
        // IHDR: length (8..12), type (12..16), width and height (16..24), ..., CRC (29..33).
        bytes[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        bytes[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.png");
        std::fs::write(&path, &bytes).unwrap();
        let e = read_image(&path).unwrap_err().to_string();
        assert!(e.contains("huge.png") && e.contains("100000 wide × 100000 high") && e.contains("limit"), "{e}");
    }
}
