//! Decoder-only transfer: start a student from a trained one and keep its encoder fixed.
//!
//! Nano-U's stages are enc1, enc2, enc3, bottleneck, dec1, dec2, dec3, then the head.
//! [`Freeze::Encoder`] fixes enc1..enc3; the bottleneck trains with the decoder (dec1..dec3 +
//! head). [`Freeze::EncoderAndBottleneck`] also fixes the bottleneck, so that exactly the
//! paper's "decoder" trains. The bottleneck does not count as encoder by default because it
//! measured better on `bench/transfer.sh` (garden → field, 140 unseen field frames): mIoU 0.697
//! with the bottleneck training vs 0.664 with it frozen (scratch 0.712), and it costs little.
//!
//! A frozen stage runs exactly as at inference, on the device without autodiff: its batch
//! norms fold their running statistics (no batch statistics, no running-statistics update),
//! its activation observers are read, not updated, and no gradient reaches its parameters,
//! so the optimizer leaves them untouched. What the decoder trains on is therefore what the
//! exported INT8 encoder computes, and the frozen part costs no backward pass.

use std::path::Path;

use burn::module::Module;
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::store::checkpoint::{Checkpoint, ModelKind};
use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::quant::fake_quant::fake_quant;
use crate::models::nano_u::{INPUT_QPARAMS, NanoU};
use crate::quant::observer::{QuantMode, QuantState};

/// Which leading stages of the student stay fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Freeze {
    /// Nothing: fine-tune the whole student from the init checkpoint.
    None,
    /// enc1, enc2, enc3: the bottleneck trains with the decoder (dec1..dec3 + head).
    Encoder,
    /// enc1, enc2, enc3 and the bottleneck: only the paper's decoder (dec1..dec3 + head) trains.
    EncoderAndBottleneck,
}

impl Freeze {
    /// Number of leading stages kept fixed.
    pub fn frozen_stages(self) -> usize {
        match self {
            Freeze::None => 0,
            Freeze::Encoder => 3,
            Freeze::EncoderAndBottleneck => 4,
        }
    }

    /// The command-line spelling.
    pub fn name(self) -> &'static str {
        match self {
            Freeze::None => "none",
            Freeze::Encoder => "encoder",
            Freeze::EncoderAndBottleneck => "encoder-and-bottleneck",
        }
    }
}

impl std::str::FromStr for Freeze {
    type Err = TrainError;
    fn from_str(s: &str) -> Result<Self> {
        [Freeze::None, Freeze::Encoder, Freeze::EncoderAndBottleneck].into_iter().find(|f| f.name() == s).ok_or_else(|| {
            TrainError::Config { field: "freeze", reason: format!("unknown value {s:?} (expected none, encoder or encoder-and-bottleneck)") }
        })
    }
}

/// Where a transfer run starts.
#[derive(Clone, Copy, Debug)]
pub struct StudentInit<'a> {
    /// A student checkpoint (e.g. `runs/garden/student/best.ckpt`): weights and observers.
    pub checkpoint: &'a Path,
    /// What stays fixed.
    pub freeze: Freeze,
}

/// Loads the init student onto `device` (autodiff for training), built with `config`'s BN
/// momentum; its observers continue with `config`'s observer momentum. A teacher checkpoint, or
/// a student without observers, is an error naming the file.
pub fn load_init(path: &Path, device: &Device, config: &TrainConfig) -> Result<(NanoU, QuantState)> {
    let ckpt = Checkpoint::load(path)?;
    if ckpt.state.kind != ModelKind::Student {
        return Err(TrainError::Corrupt {
            what: "--init checkpoint",
            path: path.into(),
            reason: format!("holds a {:?}; --init needs a Nano-U student checkpoint (e.g. runs/student/best.ckpt)", ckpt.state.kind).to_lowercase(),
        });
    }
    let stored = ckpt.into_student(path, &config.student_architecture(), device)?;
    let mut quant = stored.observers.ok_or_else(|| TrainError::Corrupt {
        what: "--init checkpoint",
        path: path.into(),
        reason: "the student has no activation observers".into(),
    })?;
    quant.momentum = config.observer_momentum;
    Ok((stored.model, quant))
}

/// The student's training forward with its first `frozen` stages run as at inference (see the
/// module docs); the other stages and the head run in `qs.mode` on `x`'s (autodiff) device.
/// Call `qs.begin(mode)` first, as for [`NanoU::forward`].
pub fn forward_frozen_prefix(model: &NanoU, x: Tensor<4>, qs: &mut QuantState, frozen: usize) -> Result<Tensor<4>> {
    let train_mode = qs.mode;
    let device = x.device();
    let x = x.detach().without_autodiff();
    let (mut x, mut q) = match train_mode {
        QuantMode::Float => (x, None),
        _ => (fake_quant(x, INPUT_QPARAMS), Some(INPUT_QPARAMS)),
    };
    let frozen = frozen.min(model.stages.len());
    // Observers of frozen stages are read (Frozen), never moved by the new domain's batches.
    qs.mode = if train_mode == QuantMode::Float { QuantMode::Float } else { QuantMode::Frozen };
    for stage in &model.stages[..frozen] {
        (x, q) = stage.valid().forward(x, q, qs)?;
    }
    qs.mode = train_mode;
    // Back onto the training device as a constant: the gradient stops here.
    let mut x = x.to_device(&device);
    for stage in &model.stages[frozen..] {
        (x, q) = stage.forward(x, q, qs)?;
    }
    Ok(model.head.forward(x, q, qs)?.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    use crate::models::nano_u::NanoUConfig;

    #[test]
    fn freeze_values_parse_and_unknown_ones_are_named() {
        assert_eq!("encoder".parse::<Freeze>().unwrap().frozen_stages(), 3);
        assert_eq!("encoder-and-bottleneck".parse::<Freeze>().unwrap().frozen_stages(), 4);
        let err = "decoder".parse::<Freeze>().unwrap_err().to_string();
        assert!(err.contains("freeze") && err.contains("decoder"), "{err}");
    }

    #[test]
    fn frozen_prefix_forward_equals_the_model_forward_at_inference() {
        let device = Device::flex();
        device.seed(3);
        let model = NanoUConfig::new().init(&device);
        let x = Tensor::<4>::random([2, 3, 60, 80], Distribution::Uniform(-1.0, 1.0), &device);
        // Observe once so the frozen comparison has calibrated observers.
        let mut qs = model.new_quant_state(0.1);
        qs.begin(QuantMode::Observe);
        model.forward(x.clone(), &mut qs).unwrap();
        for (mode, frozen) in [(QuantMode::Frozen, 4), (QuantMode::Frozen, 3), (QuantMode::Float, 4), (QuantMode::Frozen, 0)] {
            let (mut a, mut b) = (qs.clone(), qs.clone());
            a.begin(mode);
            b.begin(mode);
            let want = model.forward(x.clone(), &mut a).unwrap().into_data().try_to_vec::<f32>().unwrap();
            let got = forward_frozen_prefix(&model, x.clone(), &mut b, frozen).unwrap().into_data().try_to_vec::<f32>().unwrap();
            assert_eq!(got, want, "{mode:?} frozen={frozen}");
        }
    }

    #[test]
    fn frozen_stages_get_no_gradient_and_keep_their_observers() {
        let device = Device::flex().autodiff();
        device.seed(4);
        let model = NanoUConfig::new().init(&device);
        let x = Tensor::<4>::random([2, 3, 60, 80], Distribution::Uniform(-1.0, 1.0), &device);
        let mut qs = model.new_quant_state(0.1);
        qs.begin(QuantMode::Observe);
        model.forward(x.clone(), &mut qs).unwrap();
        let before = qs.clone();
        qs.begin(QuantMode::Observe);
        let y = forward_frozen_prefix(&model, x.mul_scalar(3.0), &mut qs, 4).unwrap();
        let grads = y.sum().backward();
        let enc = &model.stages[0].blocks[0].depthwise.weight;
        let dec = &model.stages[4].blocks[0].depthwise.weight;
        assert!(enc.grad(&grads).is_none(), "a frozen weight got a gradient");
        assert!(dec.grad(&grads).is_some(), "a decoder weight got no gradient");
        // 4 quantization points per stage: the first 16 are the frozen stages'.
        assert_eq!(qs.observers[..16], before.observers[..16]);
        assert_ne!(qs.observers[16..], before.observers[16..]);
    }
}
