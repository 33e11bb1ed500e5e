//! Camera and sensor effects at output resolution: exposure, white balance, gamma, vignetting,
//! motion and defocus blur, Gaussian noise, and optional JPEG compression (the OV2640 outputs
//! JPEG).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::noise::hash;
use super::scene::Frame;
use crate::error::DataError;
use nanou_tflite::contract::{INPUT_H, INPUT_W};

const W: usize = INPUT_W;
const H: usize = INPUT_H;

fn tone(img: &mut [f32], fr: &Frame) {
    let (cx, cy) = ((W as f32 - 1.0) / 2.0, (H as f32 - 1.0) / 2.0);
    for y in 0..H {
        for x in 0..W {
            let r2 = (((x as f32 - cx) / cx).powi(2) + ((y as f32 - cy) / cy).powi(2)) / 2.0;
            let vig = 1.0 - fr.vignette * r2;
            for c in 0..3 {
                let i = (y * W + x) * 3 + c;
                let v = (img[i] * fr.exposure * fr.white_balance[c]).clamp(0.0, 1.0);
                img[i] = v.powf(fr.gamma) * vig;
            }
        }
    }
}

fn sample_clamped(img: &[f32], x: f32, y: f32, c: usize) -> f32 {
    let xf = x.clamp(0.0, (W - 1) as f32);
    let yf = y.clamp(0.0, (H - 1) as f32);
    let (x0, y0) = (xf.floor() as usize, yf.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(W - 1), (y0 + 1).min(H - 1));
    let (tx, ty) = (xf - x0 as f32, yf - y0 as f32);
    let at = |xx: usize, yy: usize| img[(yy * W + xx) * 3 + c];
    let top = at(x0, y0) + (at(x1, y0) - at(x0, y0)) * tx;
    let bot = at(x0, y1) + (at(x1, y1) - at(x0, y1)) * tx;
    top + (bot - top) * ty
}

/// Line-kernel motion blur of `len` pixels at `angle`.
fn motion_blur(img: &mut [f32], len: f32, angle: f32) {
    if len < 0.5 {
        return;
    }
    let src = img.to_vec();
    let n = len.ceil() as usize + 1;
    let (dx, dy) = (angle.cos(), angle.sin());
    for y in 0..H {
        for x in 0..W {
            for c in 0..3 {
                let mut acc = 0.0;
                for k in 0..n {
                    let t = (k as f32 / (n - 1) as f32 - 0.5) * len;
                    acc += sample_clamped(&src, x as f32 + t * dx, y as f32 + t * dy, c);
                }
                img[(y * W + x) * 3 + c] = acc / n as f32;
            }
        }
    }
}

/// Separable Gaussian blur (edges clamped).
fn defocus(img: &mut [f32], sigma: f32) {
    let r = (2.5 * sigma).ceil() as i64;
    let k: Vec<f32> = (-r..=r).map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp()).collect();
    let norm: f32 = k.iter().sum();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0f32; src.len()];
        for y in 0..H as i64 {
            for x in 0..W as i64 {
                for c in 0..3 {
                    let mut acc = 0.0;
                    for (j, w) in k.iter().enumerate() {
                        let o = j as i64 - r;
                        let (xx, yy) = if horizontal {
                            ((x + o).clamp(0, W as i64 - 1), y)
                        } else {
                            (x, (y + o).clamp(0, H as i64 - 1))
                        };
                        acc += w * src[((yy * W as i64 + xx) * 3) as usize + c];
                    }
                    out[((y * W as i64 + x) * 3) as usize + c] = acc / norm;
                }
            }
        }
        out
    };
    let h = pass(img, true);
    let v = pass(&h, false);
    img.copy_from_slice(&v);
}

fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    // Box–Muller; 1 − u keeps the logarithm finite.
    let u1: f32 = 1.0 - rng.random::<f32>();
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

fn jpeg_roundtrip(rgb: &[u8], quality: u8) -> Result<Vec<u8>, DataError> {
    let mut bytes = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
    let path = std::path::PathBuf::from("<in-memory jpeg>");
    image::ImageEncoder::write_image(enc, rgb, W as u32, H as u32, image::ExtendedColorType::Rgb8)
        .map_err(|source| DataError::Encode { path: path.clone(), source })?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .map_err(|source| DataError::Decode { path, source })?;
    Ok(img.to_rgb8().into_raw())
}

/// Applies the camera model to a rendered RGB8 frame.
pub fn expose(rgb: &[u8], fr: &Frame, jpeg: bool) -> Result<Vec<u8>, DataError> {
    let mut img: Vec<f32> = rgb.iter().map(|&v| v as f32 / 255.0).collect();
    tone(&mut img, fr);
    motion_blur(&mut img, fr.motion.0, fr.motion.1);
    defocus(&mut img, fr.defocus);
    let mut rng = ChaCha8Rng::seed_from_u64(hash(&[fr.seed, 0x5e75]));
    let out: Vec<u8> =
        img.iter().map(|&v| ((v + fr.noise_sigma * gaussian(&mut rng)).clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    if jpeg { jpeg_roundtrip(&out, fr.jpeg_quality) } else { Ok(out) }
}
