//! Hard-label BCE and the quantization-aware distillation loss (SPEC §4).

use burn::prelude::*;
use burn::tensor::activation::sigmoid;

/// Numerically stable binary cross-entropy on logits, averaged over the pixels where `valid`
/// is 1: `max(z, 0) − z·y + log(1 + e^−|z|)`. Pixels labelled "ignore" carry `valid = 0`.
/// A batch without any valid pixel gives 0 (the `max(1, count)` denominator).
pub fn bce_with_logits(logits: Tensor<4>, labels: Tensor<4>, valid: Tensor<4>) -> Tensor<1> {
    let per_pixel = logits.clone().clamp_min(0.0) - logits.clone() * labels
        + logits.abs().neg().exp().log1p();
    let count = valid.clone().sum().clamp_min(1.0);
    (per_pixel * valid).sum() / count
}

/// `L = α·T²·mean((σ(z_t/T) − σ(z_s/T))²) + (1−α)·BCE(z_s, y)`.
///
/// The distillation term averages over every pixel (the teacher has an opinion everywhere,
/// including where the label is "ignore"); the BCE term only over labelled pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DistillLoss {
    /// Softening temperature T.
    pub temperature: f32,
    /// Weight α of the distillation term.
    pub alpha: f32,
}

impl DistillLoss {
    /// The loss for student logits `z_s`, teacher logits `z_t`, labels and validity mask.
    pub fn forward(&self, student: Tensor<4>, teacher: Tensor<4>, labels: Tensor<4>, valid: Tensor<4>) -> Tensor<1> {
        let t = self.temperature;
        let soft_s = sigmoid(student.clone().div_scalar(t));
        let soft_t = sigmoid(teacher.div_scalar(t));
        let kd = (soft_t - soft_s).square().mean().mul_scalar(self.alpha * t * t);
        let hard = bce_with_logits(student, labels, valid).mul_scalar(1.0 - self.alpha);
        kd + hard
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t4(v: &[f32], device: &Device) -> Tensor<4> {
        Tensor::<1>::from_floats(v, device).reshape([1, 1, 1, v.len()])
    }

    fn scalar(t: Tensor<1>) -> f32 {
        t.into_scalar::<f32>()
    }

    #[test]
    fn bce_hand_values_ignore_masked_pixels() {
        let d = Device::flex();
        // Pixels: (z=0,y=1) → ln 2; (z=2,y=0) → ln(1+e²); (z=-3,y=1) → ln(1+e³);
        // the 4th pixel (z=50, y=0) is "ignore" and must not contribute.
        let z = t4(&[0.0, 2.0, -3.0, 50.0], &d);
        let y = t4(&[1.0, 0.0, 1.0, 0.0], &d);
        let v = t4(&[1.0, 1.0, 1.0, 0.0], &d);
        let want = (0.693_147_2 + 2.126_928 + 3.048_587_4) / 3.0;
        assert!((scalar(bce_with_logits(z, y, v)) - want).abs() < 1e-5);
    }

    #[test]
    fn bce_is_finite_for_huge_logits() {
        let d = Device::flex();
        let v = scalar(bce_with_logits(t4(&[1e4, -1e4], &d), t4(&[0.0, 1.0], &d), t4(&[1.0, 1.0], &d)));
        assert!((v - 1e4).abs() < 1.0, "{v}");
    }

    #[test]
    fn distill_hand_values() {
        let d = Device::flex();
        // T = 2, α = 0.5, one pixel z_s = 2, z_t = −2, y = 0:
        // σ(1) − σ(−1) = 0.462117157; squared 0.213552… ·T² = 0.854208… ·α = 0.427104
        // BCE(2, 0) = ln(1 + e²) = 2.126928 ·(1−α) = 1.063464. Total 1.490568.
        let loss = DistillLoss { temperature: 2.0, alpha: 0.5 };
        let v = scalar(loss.forward(t4(&[2.0], &d), t4(&[-2.0], &d), t4(&[0.0], &d), t4(&[1.0], &d)));
        assert!((v - 1.490_568).abs() < 1e-5, "{v}");
        // α = 0 is plain BCE; identical teacher and student leave only the BCE part.
        let plain = DistillLoss { temperature: 4.0, alpha: 0.0 };
        let v = scalar(plain.forward(t4(&[0.0], &d), t4(&[9.0], &d), t4(&[1.0], &d), t4(&[1.0], &d)));
        assert!((v - 0.693_147_2).abs() < 1e-6);
        let same = DistillLoss { temperature: 8.0, alpha: 0.3 };
        let v = scalar(same.forward(t4(&[1.5], &d), t4(&[1.5], &d), t4(&[1.0], &d), t4(&[1.0], &d)));
        assert!((v - 0.7 * 0.201_413).abs() < 1e-5, "{v}");
    }
}
