//! Snapshot of the generated source for a tiny hand-built model, and the error path for an
//! op the compile-time engine does not emit.

use nanou_tflite::{
    Activation, Conv2DOptions, DType, Graph, OpKind, Operator, Padding, Pool2DOptions,
    Quantization, Tensor,
};

use crate::codegen::{CodegenOptions, generate};

fn act(name: &str, shape: &[usize], scale: f32, zp: i64) -> Tensor {
    Tensor {
        name: name.into(),
        shape: shape.to_vec(),
        dtype: DType::Int8,
        quant: Some(Quantization::per_tensor(scale, zp)),
        data: None,
    }
}

/// input 1×4×4×2 → CONV_2D 1×1 (2→3, per-channel, ReLU) → MAX_POOL_2D 2×2 → 1×2×2×3.
fn tiny_graph() -> Graph {
    let weights: Vec<i8> = vec![1, -2, 3, 4, -5, 6];
    let bias: Vec<i32> = vec![10, -20, 30];
    let tensors = vec![
        act("input", &[1, 4, 4, 2], 0.5, -1),
        Tensor {
            name: "w".into(),
            shape: vec![3, 1, 1, 2],
            dtype: DType::Int8,
            quant: Some(Quantization {
                scale: vec![0.1, 0.2, 0.05],
                zero_point: vec![0, 0, 0],
                axis: 0,
            }),
            data: Some(weights.iter().map(|&v| v as u8).collect()),
        },
        Tensor {
            name: "b".into(),
            shape: vec![3],
            dtype: DType::Int32,
            quant: Some(Quantization {
                scale: vec![0.05, 0.1, 0.025],
                zero_point: vec![0, 0, 0],
                axis: 0,
            }),
            data: Some(bias.iter().flat_map(|v| v.to_le_bytes()).collect()),
        },
        act("conv", &[1, 4, 4, 3], 0.25, -128),
        act("pool", &[1, 2, 2, 3], 0.25, -128),
    ];
    let conv = Conv2DOptions {
        padding: Padding::Same,
        stride_h: 1,
        stride_w: 1,
        dilation_h: 1,
        dilation_w: 1,
        activation: Activation::Relu,
    };
    let pool = Pool2DOptions {
        padding: Padding::Valid,
        stride_h: 2,
        stride_w: 2,
        filter_h: 2,
        filter_w: 2,
        activation: Activation::None,
    };
    Graph {
        tensors,
        operators: vec![
            Operator {
                kind: OpKind::Conv2D(conv),
                inputs: vec![Some(0), Some(1), Some(2)],
                outputs: vec![3],
            },
            Operator {
                kind: OpKind::MaxPool2D(pool),
                inputs: vec![Some(3)],
                outputs: vec![4],
            },
        ],
        inputs: vec![0],
        outputs: vec![4],
        ..Graph::default()
    }
}

/// A chain: expands to the row-pipeline form.
#[test]
fn tiny_model_expansion_snapshot() {
    let src = generate(&tiny_graph(), &CodegenOptions { model_path: None, pipeline: Default::default() });
    // The source must parse as Rust items before it is worth snapshotting.
    syn::parse_str::<syn::File>(&src).expect("generated code parses");
    assert!(src.contains("pub const STREAMED: bool = true;"), "{src}");
    insta::assert_snapshot!(src);
}

/// The same graph with an AVERAGE_POOL_2D (no row stage): the whole-tensor form.
#[test]
fn tiny_whole_tensor_model_expansion_snapshot() {
    let mut g = tiny_graph();
    let OpKind::MaxPool2D(o) = g.operators[1].kind else { unreachable!() };
    g.operators[1].kind = OpKind::AveragePool2D(o);
    let src = generate(&g, &CodegenOptions { model_path: None, pipeline: Default::default() });
    syn::parse_str::<syn::File>(&src).expect("generated code parses");
    assert!(src.contains("pub const STREAMED: bool = false;"), "{src}");
    insta::assert_snapshot!(src);
}

#[test]
fn unsupported_op_is_a_compile_error_naming_op_and_index() {
    let mut g = tiny_graph();
    // LOGISTIC (lowered to a lookup table) has no compile-time emitter yet.
    g.tensors.push(act("sig", &[1, 2, 2, 3], 1.0 / 256.0, -128));
    g.operators.push(Operator {
        kind: OpKind::Logistic,
        inputs: vec![Some(4)],
        outputs: vec![5],
    });
    g.outputs = vec![5];
    let src = generate(&g, &CodegenOptions { model_path: None, pipeline: Default::default() });
    assert!(src.starts_with("::core::compile_error!"), "{src}");
    assert!(src.contains("op 2 (LOGISTIC)"), "{src}");
}
