//! Upper bounds on sizes and counts, checked before anything is allocated, so that a typo
//! (`--size 99999x99999`, `--sequences 4000000000`) or a hostile file header is a clear error
//! naming the flag or file and the limit, never an allocation abort. One table for every verb.

use crate::error::DataError;

/// Longest image side (pixels) that is decoded or produced.
pub const MAX_IMAGE_SIDE: usize = 16_384;
/// Most pixels of one image (about 50 Mpx: a 150 MB RGB buffer; `prepare` holds a few at once).
pub const MAX_IMAGE_PIXELS: usize = 50_000_000;
/// Most sequences `synth` generates.
pub const MAX_SYNTH_SEQUENCES: usize = 100_000;
/// Most frames per sequence `synth` generates.
pub const MAX_SYNTH_FRAMES: usize = 100_000;
/// Most frames of one `synth` dataset (its manifest is held in memory: ~200 bytes a frame).
pub const MAX_SYNTH_TOTAL_FRAMES: usize = 1_000_000;

/// Checks a `w`×`h` image size against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`]; `what`
/// names the flag or file in the error.
pub fn check_image_size(what: &str, w: usize, h: usize) -> Result<(), DataError> {
    let too_large = |limit: String| Err(DataError::Limit { what: what.to_string(), value: format!("{w} wide × {h} high"), limit });
    if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return too_large(format!("{MAX_IMAGE_SIDE} pixels per side"));
    }
    match w.checked_mul(h) {
        Some(p) if p <= MAX_IMAGE_PIXELS => Ok(()),
        _ => too_large(format!("{MAX_IMAGE_PIXELS} pixels")),
    }
}

/// Checks a count against its limit; `what` names the flag.
pub fn check_count(what: &str, value: usize, max: usize) -> Result<(), DataError> {
    if value > max {
        return Err(DataError::Limit { what: what.to_string(), value: value.to_string(), limit: max.to_string() });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_at_the_limit_pass_and_beyond_fail_with_the_flag_named() {
        assert!(check_image_size("--size", 60, 80).is_ok());
        assert!(check_image_size("--size", MAX_IMAGE_SIDE, MAX_IMAGE_PIXELS / MAX_IMAGE_SIDE).is_ok());
        for (w, h) in [(MAX_IMAGE_SIDE + 1, 1), (1, MAX_IMAGE_SIDE + 1), (99_999, 99_999), (8000, 8000), (usize::MAX, usize::MAX)] {
            let e = check_image_size("--size", w, h).unwrap_err().to_string();
            assert!(e.contains("--size") && e.contains("limit"), "{w}x{h}: {e}");
        }
        assert!(check_count("--sequences", 5, 5).is_ok());
        let e = check_count("--sequences", 4_000_000_000, MAX_SYNTH_SEQUENCES).unwrap_err().to_string();
        assert!(e.contains("--sequences") && e.contains("4000000000") && e.contains("100000"), "{e}");
    }
}
