//! What the INT8 exporter needs from a trained student: the op sequence, the BN-folded float
//! weights, and the observed activation ranges with their quantization parameters.

use burn::prelude::*;
use nanou_kernels::quant::QuantParams;

use crate::error::{Result, TrainError};
use crate::quant::fake_quant::{round_half_away, weight_scales};
use crate::models::nano_u::{INPUT_QPARAMS, NanoU};
use crate::quant::observer::QuantState;
use crate::quant::qconv_bn::FoldedConv;

/// One op of the exported graph, in execution order.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportOp {
    /// CONV_2D (`groups == 1`) or DEPTHWISE_CONV_2D (`groups == channels`), SAME, stride 1.
    Conv {
        /// Layer path, e.g. `stages.0.blocks.1.pointwise`.
        name: String,
        /// Folded float weights and bias.
        folded: FoldedConv,
        /// Fused ReLU (false only for the logit head).
        relu: bool,
        /// Observed output range (EMA min, max).
        output_range: (f32, f32),
        /// Output quantization, [`crate::activation_qparams`] of the range.
        output: QuantParams,
    },
    /// MAX_POOL_2D, VALID, stride = kernel.
    MaxPool {
        /// Kernel `[h, w]`.
        kernel: [usize; 2],
    },
    /// RESIZE_NEAREST_NEIGHBOR by an integer factor (half_pixel_centers = true).
    UpsampleNearest {
        /// Factor `[h, w]`.
        factor: [usize; 2],
    },
}

/// A trained student ready for INT8 export.
#[derive(Clone, Debug, PartialEq)]
pub struct StudentExport {
    /// Input quantization (scale 1/127.5, zero point 0).
    pub input: QuantParams,
    /// The ops.
    pub ops: Vec<ExportOp>,
}

/// Collects the export description of `model` with the ranges of `quant` (in forward order).
pub fn export_student(model: &NanoU, quant: &QuantState) -> Result<StudentExport> {
    let mut ops = Vec::new();
    let mut index = 0usize;
    let mut conv = |name: String, folded: FoldedConv, relu: bool, ops: &mut Vec<ExportOp>| -> Result<()> {
        let obs = quant.observers.get(index).copied().unwrap_or_default();
        let output = obs.qparams().ok_or(TrainError::UncalibratedObserver { index })?;
        index += 1;
        ops.push(ExportOp::Conv { name, folded, relu, output_range: (obs.min, obs.max), output });
        Ok(())
    };
    for (si, stage) in model.stages.iter().enumerate() {
        if stage.upsample != [1, 1] {
            ops.push(ExportOp::UpsampleNearest { factor: stage.upsample });
        }
        for (bi, block) in stage.blocks.iter().enumerate() {
            conv(format!("stages.{si}.blocks.{bi}.depthwise"), block.depthwise.folded(), true, &mut ops)?;
            conv(format!("stages.{si}.blocks.{bi}.pointwise"), block.pointwise.folded(), true, &mut ops)?;
        }
        if stage.pool != [1, 1] {
            ops.push(ExportOp::MaxPool { kernel: stage.pool });
        }
    }
    conv("head".into(), model.head.folded(), false, &mut ops)?;
    Ok(StudentExport { input: INPUT_QPARAMS, ops })
}

/// Int8 weights and per-channel scales of a folded conv, by the same rule (and the same code)
/// as the training-time fake quantization: `scale = max|w| / 127`, round half away, ±127.
pub fn quantize_weights(folded: &FoldedConv) -> (Vec<i8>, Vec<f32>) {
    let device = Device::flex();
    let w = Tensor::<4>::from_data(TensorData::new(folded.weight.clone(), folded.weight_shape), &device);
    let scales = weight_scales(w.clone());
    let s4 = scales.clone().reshape([folded.weight_shape[0], 1, 1, 1]);
    let q = round_half_away(w / s4).clamp(-127.0, 127.0);
    let q = q.into_data().try_to_vec::<f32>().unwrap_or_default().into_iter().map(|v| v as i8).collect();
    (q, scales.into_data().try_to_vec::<f32>().unwrap_or_default())
}

/// Int32 bias at scale `input_scale · weight_scale[c]`, zero point 0 (round half away).
pub fn quantize_bias(bias: &[f32], input_scale: f32, weight_scales: &[f32]) -> Vec<i32> {
    bias.iter()
        .zip(weight_scales)
        .map(|(&b, &s)| nanou_kernels::quant::round_half_away_f32(b / (s * input_scale)) as i32)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::nano_u::NanoUConfig;
    use crate::quant::observer::QuantMode;

    #[test]
    fn export_lists_the_35_op_reference_topology() {
        let device = Device::flex().autodiff();
        let model = NanoUConfig::new().init(&device);
        let mut qs = model.new_quant_state(0.01);
        assert!(matches!(export_student(&model, &qs), Err(TrainError::UncalibratedObserver { index: 0 })));
        qs.begin(QuantMode::Observe);
        let x = Tensor::<4>::random([2, 3, 60, 80], burn::tensor::Distribution::Uniform(-1.0, 1.0), &device);
        model.forward(x, &mut qs).unwrap();
        let e = export_student(&model, &qs).unwrap();
        let count = |f: &dyn Fn(&ExportOp) -> bool| e.ops.iter().filter(|o| f(o)).count();
        assert_eq!(e.ops.len(), 35);
        assert_eq!(count(&|o| matches!(o, ExportOp::Conv { folded, .. } if folded.groups > 1)), 14);
        assert_eq!(count(&|o| matches!(o, ExportOp::Conv { folded, .. } if folded.groups == 1)), 15);
        assert_eq!(count(&|o| matches!(o, ExportOp::MaxPool { .. })), 3);
        assert_eq!(count(&|o| matches!(o, ExportOp::UpsampleNearest { .. })), 3);
        // Weights requantize within half a step of the folded floats.
        if let ExportOp::Conv { folded, .. } = &e.ops[0] {
            let (q, s) = quantize_weights(folded);
            let per = folded.weight.len() / s.len();
            for (i, (&w, &qi)) in folded.weight.iter().zip(&q).enumerate() {
                assert!((w - qi as f32 * s[i / per]).abs() <= 0.5 * s[i / per] * 1.0001);
            }
        }
    }
}
