//! Snapshot of the generated source for a tiny hand-built model, and the error path for an
//! op the compile-time engine does not emit.

use nanou_tflite::build::{int8_activation as act, int8_const, int32_const};
use nanou_tflite::{
    Activation, Conv2DOptions, Graph, OpKind, Padding, Pool2DOptions, Quantization,
};

use crate::codegen::{CodegenOptions, Optimize, generate};

/// input 1×4×4×2 → CONV_2D 1×1 (2→3, per-channel, ReLU) → MAX_POOL_2D 2×2 → 1×2×2×3.
fn tiny_graph() -> Graph {
    let per_channel = |scale: Vec<f32>| Quantization {
        zero_point: vec![0; scale.len()],
        scale,
        axis: 0,
    };
    let mut g = Graph::default();
    let input = g.push_tensor(act("input", &[1, 4, 4, 2], 0.5, -1));
    let w = g.push_tensor(int8_const(
        "w",
        &[3, 1, 1, 2],
        &[1, -2, 3, 4, -5, 6],
        per_channel(vec![0.1, 0.2, 0.05]),
    ));
    let b = g.push_tensor(int32_const(
        "b",
        &[3],
        &[10, -20, 30],
        Some(per_channel(vec![0.05, 0.1, 0.025])),
    ));
    let conv = g.push_tensor(act("conv", &[1, 4, 4, 3], 0.25, -128));
    let pool = g.push_tensor(act("pool", &[1, 2, 2, 3], 0.25, -128));
    let conv_opts = Conv2DOptions::unit_stride(Padding::Same, Activation::Relu);
    g.push_op(OpKind::Conv2D(conv_opts), vec![Some(input), Some(w), Some(b)], vec![conv]);
    let pool_opts = Pool2DOptions::tiling(2, 2, Activation::None);
    g.push_op(OpKind::MaxPool2D(pool_opts), vec![Some(conv)], vec![pool]);
    g.inputs = vec![input];
    g.outputs = vec![pool];
    g
}

/// A chain: expands to the row-pipeline form.
#[test]
fn tiny_model_expansion_snapshot() {
    let src = generate(&tiny_graph(), &CodegenOptions { model_path: None, pipeline: Default::default(), optimize: Default::default() });
    // The source must parse as Rust items before it is worth snapshotting.
    syn::parse_str::<syn::File>(&src).expect("generated code parses");
    assert!(src.contains("pub const STREAMED: bool = true;"), "{src}");
    insta::assert_snapshot!(src);
}

/// `optimize = size`: every stage calls its kernel kind's run-time-parametrised instance, none
/// a per-shape one.
#[test]
fn size_setting_calls_only_the_compact_stages() {
    let src = generate(&tiny_graph(), &CodegenOptions { model_path: None, pipeline: Default::default(), optimize: Optimize::Size });
    syn::parse_str::<syn::File>(&src).expect("generated code parses");
    for stage in ["pointwise_row_compact(", "max_pool_row_compact("] {
        assert!(src.contains(stage), "{stage} missing:\n{src}");
    }
    assert!(!src.contains("_fixed::<"), "a per-shape instance in the size setting:\n{src}");
}

/// The speed setting gives TinyAgri's Cortex-M4 kernels their per-layer tables: all 14
/// pointwise convs of its DWSep blocks and the 13 3×3 depthwise convs of depth 4, 8 or 16 are
/// byte-floored (ReLU from zero point -128); the first depthwise (3 channels) and the 4 → 1
/// output conv take none.
#[test]
fn speed_setting_gives_the_byte_floored_layers_tables() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/models/TinyAgri.tflite");
    let g = nanou_tflite::read_file(path).expect("the TinyAgri fixture");
    let src = generate(&g, &CodegenOptions { model_path: None, pipeline: Default::default(), optimize: Default::default() });
    assert_eq!(src.matches("stream::depthwise_row_3x3_table::<").count(), 13);
    assert_eq!(src.matches("stream::pointwise_row_table::<").count(), 14);
    assert_eq!(src.matches("\nstatic T").count(), 27);
    assert_eq!(src.matches("stream::depthwise_row_3x3::<3,").count(), 1);
    assert_eq!(src.matches("stream::pointwise_row_fixed::<4, 1,").count(), 1);
}

/// The same graph with an AVERAGE_POOL_2D (no row stage): the whole-tensor form.
#[test]
fn tiny_whole_tensor_model_expansion_snapshot() {
    let mut g = tiny_graph();
    let OpKind::MaxPool2D(o) = g.operators[1].kind else { unreachable!() };
    g.operators[1].kind = OpKind::AveragePool2D(o);
    let src = generate(&g, &CodegenOptions { model_path: None, pipeline: Default::default(), optimize: Default::default() });
    syn::parse_str::<syn::File>(&src).expect("generated code parses");
    assert!(src.contains("pub const STREAMED: bool = false;"), "{src}");
    insta::assert_snapshot!(src);
}

#[test]
fn unsupported_op_is_a_compile_error_naming_op_and_index() {
    let mut g = tiny_graph();
    // LOGISTIC (lowered to a lookup table) has no compile-time emitter yet.
    let sig = g.push_tensor(act("sig", &[1, 2, 2, 3], 1.0 / 256.0, -128));
    g.push_op(OpKind::Logistic, vec![Some(4)], vec![sig]);
    g.outputs = vec![sig];
    let src = generate(&g, &CodegenOptions { model_path: None, pipeline: Default::default(), optimize: Default::default() });
    assert!(src.starts_with("::core::compile_error!"), "{src}");
    assert!(src.contains("op 2 (LOGISTIC)"), "{src}");
}
