//! Decoder-only transfer: a student started from another student's checkpoint with the encoder
//! frozen keeps the encoder (weights, BN statistics, observers) bit for bit while the decoder
//! learns.

mod synthetic;

use burn::prelude::*;
use nanou_train::quant::qconv_bn::QConvBn;
use nanou_train::{Freeze, NanoU, StudentInit, TrainConfig, load_student, train_student, train_student_from, train_teacher};

fn config(epochs: usize) -> TrainConfig {
    synthetic::quick_config("transfer-test", epochs, 4)
}

fn bits<const D: usize>(t: Tensor<D>) -> Vec<u32> {
    t.into_data().try_to_vec::<f32>().unwrap().iter().map(|v| v.to_bits()).collect()
}

/// Weights, BN affine parameters and BN running statistics of one conv layer.
fn conv_state(c: &QConvBn) -> Vec<Vec<u32>> {
    vec![bits(c.weight.val()), bits(c.gamma.val()), bits(c.beta.val()), bits(c.running_mean.value()), bits(c.running_var.value())]
}

fn stage_state(m: &NanoU, stage: usize) -> Vec<Vec<u32>> {
    m.stages[stage].blocks.iter().flat_map(|b| [conv_state(&b.depthwise), conv_state(&b.pointwise)]).flatten().collect()
}

#[test]
fn frozen_encoder_stays_bit_identical_while_the_decoder_learns() {
    let dir = tempfile::tempdir().unwrap();
    let (train, val) = (synthetic::samples(8, 1), synthetic::samples(4, 2));
    let c1 = config(1);
    let teacher = train_teacher(&synthetic::run_spec(&c1, &train, &val, &dir.path().join("teacher")), &mut |_| {}).unwrap();
    let source = train_student(&synthetic::run_spec(&c1, &train, &val, &dir.path().join("source")), &teacher.best_checkpoint, &mut |_| {}).unwrap();

    // "New domain": other samples, two epochs, enc1..enc3 frozen (the bottleneck trains).
    let (train2, val2) = (synthetic::samples(8, 7), synthetic::samples(4, 8));
    let c2 = config(2);
    let init = StudentInit { checkpoint: &source.best_checkpoint, freeze: Freeze::Encoder };
    let out = dir.path().join("transfer");
    let moved = train_student_from(&synthetic::run_spec(&c2, &train2, &val2, &out), &teacher.best_checkpoint, Some(&init), &mut |_| {}).unwrap();
    assert_eq!(moved.epochs_done, 2);

    let device = Device::flex();
    let (before, q_before) = load_student(&source.best_checkpoint, &device).unwrap();
    let (after, q_after) = load_student(&moved.last_checkpoint, &device).unwrap();
    for stage in 0..3 {
        assert!(stage_state(&before, stage) == stage_state(&after, stage), "frozen stage {stage} changed");
    }
    // 2 blocks × 2 quantization points per stage: the first 12 observers belong to the frozen part.
    assert_eq!(q_before.observers[..12], q_after.observers[..12]);
    for stage in 3..7 {
        assert!(stage_state(&before, stage) != stage_state(&after, stage), "decoder stage {stage} did not train");
    }
    assert_ne!(bits(before.head.weight.val()), bits(after.head.weight.val()), "head did not train");

    // A teacher is not a valid --init.
    let bad = StudentInit { checkpoint: &teacher.best_checkpoint, freeze: Freeze::Encoder };
    let err = train_student_from(&synthetic::run_spec(&c2, &train2, &val2, &dir.path().join("bad")), &teacher.best_checkpoint, Some(&bad), &mut |_| {})
        .err()
        .expect("a teacher checkpoint as --init must fail")
        .to_string();
    assert!(err.contains("--init") && err.contains("teacher"), "{err}");
}
