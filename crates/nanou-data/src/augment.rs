//! Training-time augmentation: geometric transforms applied jointly to image and mask,
//! photometric jitter applied to the image only.
//!
//! Every call draws the same six random numbers in the same order (flip, angle, brightness,
//! contrast, saturation, hue) whatever the settings, so the result is a pure function of the
//! RNG state and changing one setting never reshuffles the others.

use rand::Rng;

use crate::error::DataError;

/// Augmentation settings. Images are the normalized floats of [`crate::Sample::image`].
///
/// Serialized as the `[augment]` table of a training preset: unknown fields are an error, and
/// missing ones may be left out (a preset fills them from its own recipe).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Augment {
    /// Probability of a horizontal flip.
    pub hflip: f32,
    /// Rotation angle drawn uniformly from ±`rotate_deg` degrees (reflect fill); 0 disables.
    pub rotate_deg: f32,
    /// Additive brightness shift drawn from ±`brightness`, in units of full scale (0..1 RGB).
    pub brightness: f32,
    /// Contrast factor drawn from `1 ± contrast`, around each channel's mean.
    pub contrast: f32,
    /// Saturation factor drawn from `1 ± saturation`, around the pixel's luma.
    pub saturation: f32,
    /// Hue rotation drawn from ±`hue` turns of the colour circle (0.05 = 18°).
    pub hue: f32,
}

impl Default for Augment {
    /// The reference's augmentation: flip p = 0.5, ±20° rotation, brightness ±0.2,
    /// contrast and saturation 0.8–1.2, hue ±0.05.
    fn default() -> Self {
        Self { hflip: 0.5, rotate_deg: 20.0, brightness: 0.2, contrast: 0.2, saturation: 0.2, hue: 0.05 }
    }
}

impl Augment {
    /// No augmentation at all.
    pub fn none() -> Self {
        Self { hflip: 0.0, rotate_deg: 0.0, brightness: 0.0, contrast: 0.0, saturation: 0.0, hue: 0.0 }
    }

    /// Checks every setting's range, naming the field: a probability in [0, 1], a rotation of
    /// at most 180°, brightness, contrast and saturation jitter of at most 1 (a factor `1 ± x`
    /// must stay ≥ 0; a shift of ±1 is full scale), hue jitter of at most half a turn.
    pub fn validate(&self) -> Result<(), DataError> {
        let ranges: [(&'static str, f32, f32); 6] = [
            ("augment.hflip", self.hflip, 1.0),
            ("augment.rotate_deg", self.rotate_deg, 180.0),
            ("augment.brightness", self.brightness, 1.0),
            ("augment.contrast", self.contrast, 1.0),
            ("augment.saturation", self.saturation, 1.0),
            ("augment.hue", self.hue, 0.5),
        ];
        for (field, value, max) in ranges {
            if !(0.0..=max).contains(&value) {
                return Err(DataError::InvalidParameter { field, reason: format!("{value} is outside [0, {max}]") });
            }
        }
        Ok(())
    }

    /// Augments one `h`×`w` sample in place: `image` is HWC×3 normalized floats, `mask` H×W labels.
    ///
    /// # Panics
    /// If the buffer lengths do not match `h`×`w`.
    pub fn apply(&self, image: &mut [f32], mask: &mut [u8], h: usize, w: usize, rng: &mut impl Rng) {
        assert_eq!(image.len(), h * w * 3, "augment: image is not {h}x{w}x3");
        assert_eq!(mask.len(), h * w, "augment: mask is not {h}x{w}");
        let symmetric = |r: &mut dyn FnMut() -> f32, m: f32| (2.0 * r() - 1.0) * m;
        let mut u = || rng.random::<f32>();
        let flip = u() < self.hflip;
        let angle = symmetric(&mut u, self.rotate_deg);
        let brightness = symmetric(&mut u, self.brightness);
        let contrast = 1.0 + symmetric(&mut u, self.contrast);
        let saturation = 1.0 + symmetric(&mut u, self.saturation);
        let hue = symmetric(&mut u, self.hue);
        if flip {
            hflip(image, mask, h, w);
        }
        if angle != 0.0 {
            rotate(image, mask, h, w, angle.to_radians());
        }
        photometric(image, brightness, contrast, saturation, hue);
    }
}

fn hflip(image: &mut [f32], mask: &mut [u8], h: usize, w: usize) {
    for y in 0..h {
        mask[y * w..(y + 1) * w].reverse();
        for x in 0..w / 2 {
            for c in 0..3 {
                image.swap((y * w + x) * 3 + c, (y * w + (w - 1 - x)) * 3 + c);
            }
        }
    }
}

/// Symmetric reflection of an index into `0..n` (`… c b a | a b c … | … c b a`), as Keras'
/// `fill_mode="reflect"`.
fn reflect(i: i64, n: usize) -> usize {
    let n = n as i64;
    let p = i.rem_euclid(2 * n);
    (if p < n { p } else { 2 * n - 1 - p }) as usize
}

/// Rotates about the image centre by `theta` radians: bilinear for the image, nearest for the mask.
fn rotate(image: &mut [f32], mask: &mut [u8], h: usize, w: usize, theta: f32) {
    let src_img = image.to_vec();
    let src_mask = mask.to_vec();
    let (s, c) = theta.sin_cos();
    let (cx, cy) = ((w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0);
    for y in 0..h {
        for x in 0..w {
            // Inverse map: where in the source does output (x, y) come from.
            let dx = x as f32 - cx;
            let dy = y as f32 - cy;
            let sx = c * dx + s * dy + cx;
            let sy = -s * dx + c * dy + cy;
            let (x0, y0) = (sx.floor(), sy.floor());
            let (fx, fy) = (sx - x0, sy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let xs = [reflect(x0, w), reflect(x0 + 1, w)];
            let ys = [reflect(y0, h), reflect(y0 + 1, h)];
            let o = (y * w + x) * 3;
            for ch in 0..3 {
                let at = |yy: usize, xx: usize| src_img[(yy * w + xx) * 3 + ch];
                let top = at(ys[0], xs[0]) * (1.0 - fx) + at(ys[0], xs[1]) * fx;
                let bot = at(ys[1], xs[0]) * (1.0 - fx) + at(ys[1], xs[1]) * fx;
                image[o + ch] = top * (1.0 - fy) + bot * fy;
            }
            let nx = reflect(sx.round() as i64, w);
            let ny = reflect(sy.round() as i64, h);
            mask[y * w + x] = src_mask[ny * w + nx];
        }
    }
}

/// Brightness, contrast, saturation, hue, in that order, in 0..1 RGB space; clamped at the end.
fn photometric(image: &mut [f32], brightness: f32, contrast: f32, saturation: f32, hue: f32) {
    if brightness == 0.0 && contrast == 1.0 && saturation == 1.0 && hue == 0.0 {
        return;
    }
    let n = (image.len() / 3).max(1) as f32;
    let mut mean = [0f32; 3];
    for px in image.chunks_exact(3) {
        for c in 0..3 {
            mean[c] += (px[c] * 0.5 + 0.5 + brightness).clamp(0.0, 1.0);
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    // Hue rotation about the grey axis in YIQ space (a linear, invertible approximation of HSV hue).
    let (hs, hc) = (hue * std::f32::consts::TAU).sin_cos();
    for px in image.chunks_exact_mut(3) {
        let mut v = [0f32; 3];
        for c in 0..3 {
            let b = (px[c] * 0.5 + 0.5 + brightness).clamp(0.0, 1.0);
            v[c] = (b - mean[c]) * contrast + mean[c];
        }
        let luma = 0.299 * v[0] + 0.587 * v[1] + 0.114 * v[2];
        for x in &mut v {
            *x = luma + (*x - luma) * saturation;
        }
        let i = 0.596 * v[0] - 0.274 * v[1] - 0.322 * v[2];
        let q = 0.211 * v[0] - 0.523 * v[1] + 0.312 * v[2];
        let (i2, q2) = (i * hc - q * hs, i * hs + q * hc);
        let rgb = [luma + 0.956 * i2 + 0.621 * q2, luma - 0.272 * i2 - 0.647 * q2, luma - 1.106 * i2 + 1.703 * q2];
        for c in 0..3 {
            px[c] = (rgb[c].clamp(0.0, 1.0) - 0.5) / 0.5;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn sample(h: usize, w: usize) -> (Vec<f32>, Vec<u8>) {
        let img = (0..h * w * 3).map(|i| ((i * 37 % 255) as f32 / 255.0 - 0.5) / 0.5).collect();
        let mask = (0..h * w).map(|i| (i % w < w / 3) as u8).collect();
        (img, mask)
    }

    #[test]
    fn same_rng_same_result() {
        let (img, mask) = sample(60, 80);
        let run = |seed| {
            let (mut i, mut m) = (img.clone(), mask.clone());
            Augment::default().apply(&mut i, &mut m, 60, 80, &mut ChaCha8Rng::seed_from_u64(seed));
            (i, m)
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn flip_only_mirrors_image_and_mask_together() {
        let (img, mask) = sample(4, 5);
        let aug = Augment { hflip: 1.0, ..Augment::none() };
        let (mut i, mut m) = (img.clone(), mask.clone());
        aug.apply(&mut i, &mut m, 4, 5, &mut ChaCha8Rng::seed_from_u64(0));
        for y in 0..4 {
            for x in 0..5 {
                assert_eq!(m[y * 5 + x], mask[y * 5 + 4 - x]);
                assert_eq!(i[(y * 5 + x) * 3 + 1], img[(y * 5 + 4 - x) * 3 + 1]);
            }
        }
    }

    #[test]
    fn none_is_identity() {
        let (img, mask) = sample(6, 8);
        let (mut i, mut m) = (img.clone(), mask.clone());
        Augment::none().apply(&mut i, &mut m, 6, 8, &mut ChaCha8Rng::seed_from_u64(9));
        assert_eq!((i, m), (img, mask));
    }

    #[test]
    fn rotation_moves_image_and_mask_consistently() {
        // A bright left-third stripe that is also the mask: after rotation, pixels labelled 1
        // must still be mostly bright (bilinear blurs only the border).
        let (h, w) = (60, 80);
        let mask: Vec<u8> = (0..h * w).map(|i| (i % w < w / 3) as u8).collect();
        let img: Vec<f32> = mask.iter().flat_map(|&m| [if m == 1 { 1.0 } else { -1.0 }; 3]).collect();
        let aug = Augment { rotate_deg: 20.0, ..Augment::none() };
        for seed in 0..5 {
            let (mut i, mut m) = (img.clone(), mask.clone());
            aug.apply(&mut i, &mut m, h, w, &mut ChaCha8Rng::seed_from_u64(seed));
            let agree = m.iter().enumerate().filter(|&(p, &l)| (i[p * 3] > 0.0) == (l == 1)).count();
            assert!(agree as f64 > 0.97 * (h * w) as f64, "seed {seed}: {agree}");
            assert_ne!(m, mask, "seed {seed}: rotation did nothing");
        }
    }

    #[test]
    fn reflect_is_symmetric() {
        let got: Vec<usize> = (-3..7).map(|i| reflect(i, 3)).collect();
        assert_eq!(got, vec![2, 1, 0, 0, 1, 2, 2, 1, 0, 0]);
    }

    #[test]
    fn saturation_zero_gives_grey() {
        let mut img = vec![0.8, -0.4, 0.1, -0.9, 0.3, 0.5];
        photometric(&mut img, 0.0, 1.0, 0.0, 0.0);
        for px in img.chunks(3) {
            assert!((px[0] - px[1]).abs() < 1e-5 && (px[1] - px[2]).abs() < 1e-5, "{px:?}");
        }
    }

    #[test]
    fn out_of_range_settings_are_refused_by_name() {
        assert!(Augment::default().validate().is_ok() && Augment::none().validate().is_ok());
        let full = Augment { hflip: 1.0, rotate_deg: 180.0, brightness: 1.0, contrast: 1.0, saturation: 1.0, hue: 0.5 };
        assert!(full.validate().is_ok());
        let cases = [
            (Augment { hflip: 2.0, ..Augment::default() }, "augment.hflip"),
            (Augment { hflip: -0.1, ..Augment::default() }, "augment.hflip"),
            (Augment { rotate_deg: f32::NAN, ..Augment::default() }, "augment.rotate_deg"),
            (Augment { brightness: f32::INFINITY, ..Augment::default() }, "augment.brightness"),
            (Augment { contrast: 1.5, ..Augment::default() }, "augment.contrast"),
            (Augment { saturation: -1.0, ..Augment::default() }, "augment.saturation"),
            (Augment { hue: 0.75, ..Augment::default() }, "augment.hue"),
        ];
        for (a, field) in cases {
            let e = a.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }
}
