//! Small hand-built graphs and file helpers shared by the integration tests.
#![allow(dead_code, unused_imports)] // each test binary uses a different subset

use std::path::{Path, PathBuf};

use nanou_tflite::build::{int8_activation as activation, int8_const, int32_const};
use nanou_tflite::{
    Activation, Conv2DOptions, DepthwiseConv2DOptions, Graph, Metadata, OpKind, Padding,
    Pool2DOptions, Quantization, ResizeNearestOptions,
};
pub use nanou_testkit::{model_path, oracle_python};

/// Bytes of a reference model.
pub fn model_bytes(name: &str) -> Vec<u8> {
    std::fs::read(model_path(name)).unwrap()
}

/// A valid int8 graph: depthwise 3×3 SAME (per-channel axis 3, two inputs: no bias) → conv 1×1 with bias
/// (per-channel axis 0) + ReLU → max pool 2×2 VALID → nearest resize back to 4×4, with a
/// metadata entry. Bias scales are input scale × weight scale, as TFLite requires.
pub fn small_graph() -> Graph {
    let dw_weights: Vec<i8> = (0..27).map(|i: i32| ((i * 37) % 255 - 127) as i8).collect();
    let per_channel = |scale: Vec<f32>, axis| Quantization {
        zero_point: vec![0; scale.len()],
        scale,
        axis,
    };
    let mut g = Graph {
        description: "hand-built".into(),
        metadata: vec![Metadata {
            name: "nanou_manifest".into(),
            data: b"{\"seed\":1}".to_vec(),
        }],
        ..Graph::default()
    };
    let input = g.push_tensor(activation("in", &[1, 4, 4, 3], 0.05, -3));
    let dw_w = g.push_tensor(int8_const(
        "dw/w",
        &[1, 3, 3, 3],
        &dw_weights,
        per_channel(vec![0.02, 0.03, 0.04], 3),
    ));
    let dw = g.push_tensor(activation("dw", &[1, 4, 4, 3], 0.1, 5));
    let pw_w = g.push_tensor(int8_const(
        "pw/w",
        &[2, 1, 1, 3],
        &[100, -2, 77, 0x85u8 as i8, 0x40, 0x7f],
        per_channel(vec![0.5, 0.25], 0),
    ));
    // dw output scale 0.1 × weight scales 0.5 and 0.25.
    let pw_b = g.push_tensor(int32_const(
        "pw/b",
        &[2],
        &[7, -9],
        Some(per_channel(vec![0.05, 0.025], 0)),
    ));
    let pw = g.push_tensor(activation("pw", &[1, 4, 4, 2], 0.2, -128));
    let pool = g.push_tensor(activation("pool", &[1, 2, 2, 2], 0.2, -128));
    let size = g.push_tensor(int32_const("size", &[2], &[4, 4], None));
    let out = g.push_tensor(activation("out", &[1, 4, 4, 2], 0.2, -128));
    let dw_opts = DepthwiseConv2DOptions::unit_stride(Padding::Same, Activation::None);
    g.push_op(OpKind::DepthwiseConv2D(dw_opts), vec![Some(input), Some(dw_w)], vec![dw]);
    let pw_opts = Conv2DOptions::unit_stride(Padding::Same, Activation::Relu);
    g.push_op(OpKind::Conv2D(pw_opts), vec![Some(dw), Some(pw_w), Some(pw_b)], vec![pw]);
    let pool_opts = Pool2DOptions::tiling(2, 2, Activation::None);
    g.push_op(OpKind::MaxPool2D(pool_opts), vec![Some(pw)], vec![pool]);
    let resize = OpKind::ResizeNearestNeighbor(ResizeNearestOptions::HALF_PIXEL);
    g.push_op(resize, vec![Some(pool), Some(size)], vec![out]);
    g.inputs = vec![input];
    g.outputs = vec![out];
    g
}

/// Path of an oracle script in `tests/oracle`.
pub fn oracle_script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/oracle")
        .join(name)
}
