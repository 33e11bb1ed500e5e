//! The validator rejects graphs the int8 engine cannot run, naming operator, op and tensor.
//! Each case breaks one rule of a valid hand-built graph (`support::small_graph`), or writes
//! a float/uint8 model and reads it back (so the file path is covered too).

mod support;

use nanou_tflite::{
    Activation, Conv2DOptions, DType, Graph, OpKind, Operator, Padding, Quantization, Rules,
    Tensor, ValidateError, read, validate, validate_with, write,
};
use nanou_tflite::build::{int32_const, int8_activation};
use support::small_graph;

// Tensor and operator indexes of `small_graph`.
const INPUT: usize = 0;
const DW_WEIGHTS: usize = 1;
const PW_WEIGHTS: usize = 3;
const PW_BIAS: usize = 4;
const PW_OUT: usize = 5;
const POOL_OUT: usize = 6;
const RESIZE_SIZE: usize = 7;
const OP_PW: usize = 1;
const OP_POOL: usize = 2;

fn error_of(patch: impl FnOnce(&mut Graph)) -> ValidateError {
    let mut g = small_graph();
    patch(&mut g);
    validate(&g).expect_err("patched graph must not validate")
}

fn assert_mentions(err: &ValidateError, parts: &[&str]) {
    let text = err.to_string();
    for p in parts {
        assert!(text.contains(p), "{text:?} lacks {p:?}");
    }
}

#[test]
fn small_graph_is_valid() {
    validate(&small_graph()).unwrap();
}

#[test]
fn conv_weights_must_be_per_channel_on_axis_0() {
    // Three scales along dimension 3 (the input channels) are self-consistent but wrong.
    let err = error_of(|g| {
        g.tensors[PW_WEIGHTS].quant = Some(Quantization {
            scale: vec![0.5, 0.25, 0.1],
            zero_point: vec![0; 3],
            axis: 3,
        });
    });
    assert_mentions(
        &err,
        &["operator 1 (CONV_2D)", "'pw/w'", "needs dimension 0"],
    );
}

#[test]
fn depthwise_weights_must_be_per_channel_on_axis_3() {
    let err = error_of(|g| {
        let w = &mut g.tensors[DW_WEIGHTS];
        w.shape = vec![3, 3, 1, 3];
        w.quant.as_mut().unwrap().axis = 0;
    });
    assert_mentions(&err, &["operator 0 (DEPTHWISE_CONV_2D)", "'dw/w'"]);
}

#[test]
fn weights_must_be_symmetric() {
    let err = error_of(|g| g.tensors[PW_WEIGHTS].quant.as_mut().unwrap().zero_point[1] = 3);
    assert_mentions(&err, &["'pw/w'", "symmetric"]);
}

#[test]
fn bias_zero_point_must_be_zero() {
    let err = error_of(|g| g.tensors[PW_BIAS].quant.as_mut().unwrap().zero_point[0] = 1);
    assert_mentions(
        &err,
        &["operator 1 (CONV_2D)", "'pw/b'", "zero point must be 0"],
    );
}

#[test]
fn bias_scale_must_be_input_scale_times_weight_scale() {
    let err = error_of(|g| g.tensors[PW_BIAS].quant.as_mut().unwrap().scale[1] = 0.03);
    assert_mentions(&err, &["'pw/b'", "channel 1"]);
}

#[test]
fn bias_must_be_int32() {
    let err = error_of(|g| {
        g.tensors[PW_BIAS].dtype = DType::Int8;
        g.tensors[PW_BIAS].data = Some(vec![7, 9]);
    });
    assert_mentions(&err, &["'pw/b'", "bias is Int8, expected Int32"]);
}

#[test]
fn int8_conv_needs_a_bias() {
    let err = error_of(|g| g.operators[OP_PW].inputs[2] = None);
    assert_mentions(&err, &["operator 1 (CONV_2D)", "needs a bias"]);
}

#[test]
fn conv_output_shape_must_follow_padding_and_stride() {
    let err = error_of(|g| {
        if let OpKind::Conv2D(o) = &mut g.operators[OP_PW].kind {
            o.stride_h = 2;
        }
    });
    // SAME with stride 2 on 4 rows gives 2 rows, but the output tensor has 4.
    assert_mentions(
        &err,
        &["operator 1 (CONV_2D)", "'pw'", "expected [1, 2, 4, 2]"],
    );
}

#[test]
fn op_rules_alone_leave_out_what_litert_adds() {
    // Each patch breaks only a LiteRT addition, which Rules::Ops (the engine's check) lets pass.
    let litert_only: [fn(&mut Graph); 3] = [
        |g| g.operators[OP_PW].inputs[2] = None,
        |g| g.tensors[PW_BIAS].quant.as_mut().unwrap().scale[1] = 0.03,
        |g| g.tensors[POOL_OUT].quant = Some(Quantization::per_tensor(0.3, -128)),
    ];
    for patch in litert_only {
        let mut g = small_graph();
        patch(&mut g);
        assert!(validate(&g).is_err());
        validate_with(&g, Rules::Ops).unwrap();
    }
    // An op rule fails under both.
    let mut g = small_graph();
    if let OpKind::Conv2D(o) = &mut g.operators[OP_PW].kind {
        o.stride_h = 2;
    }
    let err = validate_with(&g, Rules::Ops).unwrap_err();
    assert_mentions(&err, &["operator 1 (CONV_2D)", "expected [1, 2, 4, 2]"]);
}

#[test]
fn conv_filter_depth_must_match_input_channels() {
    let err = error_of(|g| {
        let w = &mut g.tensors[PW_WEIGHTS];
        w.shape = vec![2, 1, 1, 2];
        w.data = Some(vec![0; 4]);
    });
    assert_mentions(&err, &["'pw/w'", "2 input channels, input has 3"]);
}

#[test]
fn pool_must_keep_input_quantization() {
    let err = error_of(|g| g.tensors[POOL_OUT].quant = Some(Quantization::per_tensor(0.3, -128)));
    assert_mentions(
        &err,
        &[
            "operator 2 (MAX_POOL_2D)",
            "'pool'",
            "keeps input quantization",
        ],
    );
}

#[test]
fn pool_output_shape_is_checked() {
    let err = error_of(|g| {
        if let OpKind::MaxPool2D(o) = &mut g.operators[OP_POOL].kind {
            o.filter_h = 3;
            o.stride_h = 3;
        }
    });
    assert_mentions(&err, &["operator 2 (MAX_POOL_2D)", "expected [1, 1, 2, 2]"]);
}

#[test]
fn resize_output_must_match_the_size_constant() {
    let err = error_of(|g| {
        g.tensors[RESIZE_SIZE].data =
            Some([4i32, 8].iter().flat_map(|v| v.to_le_bytes()).collect());
    });
    assert_mentions(
        &err,
        &[
            "operator 3 (RESIZE_NEAREST_NEIGHBOR)",
            "'out'",
            "expected [1, 4, 8, 2]",
        ],
    );
}

#[test]
fn activations_need_quantization() {
    let err = error_of(|g| g.tensors[PW_OUT].quant = None);
    assert_mentions(&err, &["operator 1 (CONV_2D)", "'pw'", "is not quantized"]);
}

#[test]
fn activations_need_a_single_scale() {
    let err = error_of(|g| {
        g.tensors[PW_OUT].quant = Some(Quantization {
            scale: vec![0.2, 0.2],
            zero_point: vec![-128, -128],
            axis: 3,
        });
    });
    assert_mentions(&err, &["'pw'", "2 scales"]);
}

#[test]
fn operators_must_be_in_topological_order() {
    let err = error_of(|g| g.operators.swap(0, 1));
    assert_mentions(&err, &["operator 0 (CONV_2D)", "'dw'", "topological order"]);
}

#[test]
fn a_tensor_is_produced_once() {
    // A second copy of the resize writes 'out' again.
    let err = error_of(|g| {
        let again = g.operators[3].clone();
        g.operators.push(again);
    });
    assert_mentions(
        &err,
        &[
            "operator 4 (RESIZE_NEAREST_NEIGHBOR)",
            "'out'",
            "already defined",
        ],
    );
}

#[test]
fn graph_outputs_must_be_produced() {
    let err = error_of(|g| {
        g.tensors.push(int8_activation("orphan", &[1], 1.0, 0));
        g.outputs = vec![g.tensors.len() - 1];
    });
    assert_mentions(&err, &["graph", "'orphan'", "never produced"]);
}

#[test]
fn graph_input_index_must_exist() {
    let err = error_of(|g| g.inputs = vec![42]);
    assert_mentions(&err, &["graph input tensor 42 out of range"]);
}

#[test]
fn operator_arity_is_checked() {
    let err = error_of(|g| g.operators[OP_POOL].inputs.push(Some(INPUT)));
    assert_mentions(&err, &["operator 2 (MAX_POOL_2D)", "2 inputs, expected 1"]);
}

#[test]
fn logistic_output_must_use_the_fixed_quantization() {
    let mut g = small_graph();
    let sig = g.push_tensor(int8_activation("sig", &[1, 4, 4, 2], 1.0 / 255.0, -128));
    g.push_op(OpKind::Logistic, vec![Some(8)], vec![sig]);
    g.outputs = vec![sig];
    let err = validate(&g).unwrap_err();
    assert_mentions(&err, &["operator 4 (LOGISTIC)", "'sig'", "1/256"]);
    g.tensors[sig].quant = Some(Quantization::per_tensor(1.0 / 256.0, -128));
    validate(&g).unwrap();
}

#[test]
fn add_operands_must_broadcast() {
    let mut g = small_graph();
    let other = g.push_tensor(int8_activation("other", &[1, 3, 4, 2], 0.2, 0));
    let sum = g.push_tensor(int8_activation("sum", &[1, 4, 4, 2], 0.2, 0));
    g.inputs.push(other);
    let add = OpKind::Add {
        activation: Activation::None,
    };
    g.push_op(add, vec![Some(8), Some(other)], vec![sum]);
    g.outputs = vec![sum];
    let err = validate(&g).unwrap_err();
    assert_mentions(&err, &["operator 4 (ADD)", "do not broadcast"]);
    g.tensors[other].shape = vec![1, 1, 4, 2];
    validate(&g).unwrap();
}

#[test]
fn concatenation_shapes_must_agree_off_axis() {
    let mut g = small_graph();
    let cat = g.push_tensor(int8_activation("cat", &[1, 4, 4, 5], 0.2, -128));
    let concat = OpKind::Concatenation {
        axis: -1,
        activation: Activation::None,
    };
    g.push_op(concat, vec![Some(8), Some(0)], vec![cat]);
    g.outputs = vec![cat];
    validate(&g).unwrap();
    g.tensors[cat].shape = vec![1, 4, 4, 6];
    let err = validate(&g).unwrap_err();
    assert_mentions(
        &err,
        &[
            "operator 4 (CONCATENATION)",
            "'cat'",
            "expected [1, 4, 4, 5]",
        ],
    );
}

/// A one-conv model whose activations and weights all have element type `dtype`.
fn single_conv_model(dtype: DType) -> Graph {
    let t = |name: &str, shape: &[usize], data: Option<Vec<u8>>| Tensor {
        name: name.into(),
        shape: shape.to_vec(),
        dtype,
        quant: (dtype != DType::Float32).then(|| Quantization::per_tensor(0.5, 128)),
        data,
    };
    let elem = dtype.size();
    Graph {
        tensors: vec![
            t("x", &[1, 2, 2, 1], None),
            t("w", &[1, 1, 1, 1], Some(vec![0; elem])),
            int32_const("b", &[1], &[0], None),
            t("y", &[1, 2, 2, 1], None),
        ],
        operators: vec![Operator {
            kind: OpKind::Conv2D(Conv2DOptions::unit_stride(Padding::Valid, Activation::None)),
            inputs: vec![Some(0), Some(1), Some(2)],
            outputs: vec![3],
        }],
        inputs: vec![0],
        outputs: vec![3],
        ..Graph::default()
    }
}

#[test]
fn float_only_model_is_rejected_as_such() {
    let g = read(&write(&single_conv_model(DType::Float32)).unwrap()).unwrap();
    let err = validate(&g).unwrap_err();
    assert!(
        matches!(
            err,
            ValidateError::NotInt8 {
                operator: 0,
                dtype: DType::Float32,
                ..
            }
        ),
        "{err}"
    );
    assert_mentions(
        &err,
        &[
            "operator 0 (CONV_2D)",
            "'x'",
            "int8 models only",
            "float-only",
        ],
    );
}

#[test]
fn uint8_model_is_rejected_as_such() {
    let g = read(&write(&single_conv_model(DType::UInt8)).unwrap()).unwrap();
    let err = validate(&g).unwrap_err();
    assert!(
        matches!(
            err,
            ValidateError::NotInt8 {
                operator: 0,
                dtype: DType::UInt8,
                ..
            }
        ),
        "{err}"
    );
    assert_mentions(&err, &["uint8"]);
}

#[test]
fn in_memory_constant_size_is_checked() {
    let err = error_of(|g| g.tensors[PW_WEIGHTS].data = Some(vec![0; 5]));
    assert_mentions(&err, &["tensor 3 'pw/w'", "5 bytes", "needs 6"]);
}

#[test]
fn in_memory_quantization_arrays_are_checked() {
    let err = error_of(|g| {
        g.tensors[PW_WEIGHTS]
            .quant
            .as_mut()
            .unwrap()
            .zero_point
            .pop();
    });
    assert_mentions(&err, &["tensor 3 'pw/w'", "2 scales and 1 zero points"]);
}
