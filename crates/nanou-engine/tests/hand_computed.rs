//! Pure-Rust checks (no Python): small graphs with hand-computed outputs, and the errors bad
//! graphs must give.

use nanou_engine::{EngineError, Model, lower};
use nanou_tflite::build::{int8_activation, int8_const, int32_const};
use nanou_tflite::{
    Activation, Conv2DOptions, DepthwiseConv2DOptions, Graph, OpKind, Operator, Padding,
    Pool2DOptions, Quantization, ResizeNearestOptions, Tensor,
};

fn act(shape: &[usize], scale: f32, zp: i64) -> Tensor {
    int8_activation("", shape, scale, zp)
}

fn weights(shape: &[usize], v: &[i8], scale: f32) -> Tensor {
    int8_const("", shape, v, Quantization::per_tensor(scale, 0))
}

fn i32s(shape: &[usize], v: &[i32]) -> Tensor {
    int32_const("", shape, v, None)
}

fn graph(
    tensors: Vec<Tensor>,
    ops: Vec<(OpKind, Vec<Option<usize>>, Vec<usize>)>,
    input: usize,
    output: usize,
) -> Graph {
    Graph {
        tensors,
        operators: ops
            .into_iter()
            .map(|(kind, inputs, outputs)| Operator {
                kind,
                inputs,
                outputs,
            })
            .collect(),
        inputs: vec![input],
        outputs: vec![output],
        ..Default::default()
    }
}

fn run(g: &Graph, x: &[i8]) -> Vec<i8> {
    let mut m = Model::from_graph(g).unwrap_or_else(|e| panic!("{e}"));
    let mut y = vec![0; m.output().byte_len()];
    m.run(x, &mut y).unwrap();
    y
}

#[test]
fn pointwise_conv_with_unit_scales_is_the_integer_matmul_plus_bias() {
    // x: 2 pixels × 2 ch; W = [[1, 1], [2, -1]]; b = [0, 10]; all scales 1 → multiplier 1.
    let opts = Conv2DOptions::unit_stride(Padding::Valid, Activation::None);
    let g = graph(
        vec![
            act(&[1, 1, 2, 2], 1.0, 0),
            weights(&[2, 1, 1, 2], &[1, 1, 2, -1], 1.0),
            i32s(&[2], &[0, 10]),
            act(&[1, 1, 2, 2], 1.0, 0),
        ],
        vec![(
            OpKind::Conv2D(opts),
            vec![Some(0), Some(1), Some(2)],
            vec![3],
        )],
        0,
        3,
    );
    // pixel (1, 2): [1+2, 2-2+10]; pixel (3, 4): [3+4, 6-4+10].
    assert_eq!(run(&g, &[1, 2, 3, 4]), vec![3, 10, 7, 12]);
}

#[test]
fn depthwise_same_padding_treats_outside_as_real_zero() {
    // 3×3 ones filter over 1..9 with input zero point 5: padding is real 0, i.e. q = 5.
    // Output scale 1, zp 0: out = Σ over in-bounds neighbours of (q - 5).
    let opts = DepthwiseConv2DOptions::unit_stride(Padding::Same, Activation::None);
    let g = graph(
        vec![
            act(&[1, 3, 3, 1], 1.0, 5),
            weights(&[1, 3, 3, 1], &[1; 9], 1.0),
            i32s(&[1], &[0]),
            act(&[1, 3, 3, 1], 1.0, 0),
        ],
        vec![(
            OpKind::DepthwiseConv2D(opts),
            vec![Some(0), Some(1), Some(2)],
            vec![3],
        )],
        0,
        3,
    );
    let x: Vec<i8> = (1..=9).map(|v| v + 5).collect(); // real values 1..9
    // Neighbourhood sums of [[1,2,3],[4,5,6],[7,8,9]].
    assert_eq!(run(&g, &x), vec![12, 21, 16, 27, 45, 33, 24, 39, 28]);
}

#[test]
fn max_pool_and_relu6_clamp_in_the_quantized_domain() {
    // scale 0.5, zp 0: Relu6 caps at q = 12 (real 6).
    let opts = Pool2DOptions::tiling(2, 2, Activation::Relu6);
    let g = graph(
        vec![act(&[1, 2, 4, 1], 0.5, 0), act(&[1, 1, 2, 1], 0.5, 0)],
        vec![(OpKind::MaxPool2D(opts), vec![Some(0)], vec![1])],
        0,
        1,
    );
    assert_eq!(run(&g, &[-9, -3, 100, 1, -5, -7, 2, 3]), vec![0, 12]);
}

#[test]
fn add_rescales_both_inputs_to_the_output_scale() {
    // a = 1.0 (q 2 at scale 0.5), b = 1.0 (q 4 at 0.25) → 2.0 at scale 0.5, zp 1 → q 5.
    let g = graph(
        vec![
            act(&[1, 1, 1, 2], 0.5, 0),
            act(&[1, 1, 1, 2], 0.25, 0),
            act(&[1, 1, 1, 2], 0.5, 1),
        ],
        vec![
            // b = requantize(a) to scale 0.25, so the graph has one input.
            (OpKind::Quantize, vec![Some(0)], vec![1]),
            (
                OpKind::Add {
                    activation: Activation::None,
                },
                vec![Some(0), Some(1)],
                vec![2],
            ),
        ],
        0,
        2,
    );
    // a = [1.0, -1.5] → b = [1.0, -1.5] → sum [2.0, -3.0] → q [5, -5].
    assert_eq!(run(&g, &[2, -3]), vec![5, -5]);
}

#[test]
fn resize_nearest_half_pixel_doubles_each_pixel() {
    let g = graph(
        vec![
            act(&[1, 2, 2, 1], 1.0, 0),
            i32s(&[2], &[4, 4]),
            act(&[1, 4, 4, 1], 1.0, 0),
        ],
        vec![(
            OpKind::ResizeNearestNeighbor(ResizeNearestOptions::HALF_PIXEL),
            vec![Some(0), Some(1)],
            vec![2],
        )],
        0,
        2,
    );
    assert_eq!(
        run(&g, &[1, 2, 3, 4]),
        vec![1, 1, 2, 2, 1, 1, 2, 2, 3, 3, 4, 4, 3, 3, 4, 4]
    );
}

#[test]
fn pad_fills_with_the_zero_point_and_concat_interleaves_channels() {
    let g = graph(
        vec![
            act(&[1, 1, 2, 1], 0.1, -7),
            i32s(&[4, 2], &[0, 0, 0, 0, 1, 0, 0, 0]),
            act(&[1, 1, 3, 1], 0.1, -7),
            act(&[1, 1, 3, 2], 0.1, -7),
        ],
        vec![
            (OpKind::Pad, vec![Some(0), Some(1)], vec![2]),
            (
                OpKind::Concatenation {
                    axis: 3,
                    activation: Activation::None,
                },
                vec![Some(2), Some(2)],
                vec![3],
            ),
        ],
        0,
        3,
    );
    assert_eq!(run(&g, &[5, 6]), vec![-7, -7, 5, 5, 6, 6]);
}

#[test]
fn reshape_is_an_alias_not_a_step() {
    let g = graph(
        vec![
            act(&[1, 2, 2, 1], 1.0, 0),
            i32s(&[2], &[1, 4]),
            act(&[1, 4], 1.0, 0),
        ],
        vec![(
            OpKind::Reshape {
                new_shape: Some(vec![1, 4]),
            },
            vec![Some(0), Some(1)],
            vec![2],
        )],
        0,
        2,
    );
    let p = lower(&g).unwrap();
    assert!(p.steps.is_empty());
    assert_eq!(p.inputs, p.outputs);
    assert_eq!(run(&g, &[1, -2, 3, -4]), vec![1, -2, 3, -4]);
}

#[test]
fn unsupported_op_error_names_the_op_and_its_index() {
    // int8 SOFTMAX must output scale 1/256, zero point -128; anything else is rejected at load.
    let g = graph(
        vec![act(&[1, 4], 1.0, 0), act(&[1, 4], 1.0 / 128.0, 0)],
        vec![(OpKind::Softmax { beta: 1.0 }, vec![Some(0)], vec![1])],
        0,
        1,
    );
    let e = Model::from_graph(&g).unwrap_err().to_string();
    assert!(e.contains("op 0") && e.contains("SOFTMAX"), "{e}");
}

#[test]
fn mismatched_filter_error_names_op_and_tensor() {
    let opts = Conv2DOptions::unit_stride(Padding::Same, Activation::None);
    let mut w = weights(&[1, 1, 1, 3], &[1, 1, 1], 1.0);
    w.name = "bad_w".into();
    let g = graph(
        vec![
            act(&[1, 2, 2, 2], 1.0, 0),
            w,
            i32s(&[1], &[0]),
            act(&[1, 2, 2, 1], 1.0, 0),
        ],
        vec![(
            OpKind::Conv2D(opts),
            vec![Some(0), Some(1), Some(2)],
            vec![3],
        )],
        0,
        3,
    );
    let e = Model::from_graph(&g).unwrap_err();
    assert!(
        matches!(
            e,
            EngineError::BadTensor {
                index: 0,
                tensor: 1,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("bad_w"), "{e}");
}

#[test]
fn wrong_input_size_is_an_error_not_a_panic() {
    let g = graph(
        vec![
            act(&[1, 2, 2, 1], 1.0, 0),
            i32s(&[2], &[4, 4]),
            act(&[1, 4, 4, 1], 1.0, 0),
        ],
        vec![(
            OpKind::ResizeNearestNeighbor(ResizeNearestOptions::default()),
            vec![Some(0), Some(1)],
            vec![2],
        )],
        0,
        2,
    );
    let mut m = Model::from_graph(&g).unwrap();
    let mut y = vec![0; 16];
    assert!(matches!(
        m.run(&[0; 3], &mut y),
        Err(EngineError::Size {
            what: "input",
            expected: 4,
            got: 3
        })
    ));
    assert!(m.run_batch(&[0; 8], &mut vec![0; 32]).is_ok());
    assert!(m.run_batch(&[0; 7], &mut y).is_err());
}

#[test]
fn reference_model_plan_fits_well_below_the_papers_stack_peak() {
    let m = Model::load(nanou_testkit::model_path("TinyAgri")).unwrap();
    let p = m.plan();
    // The 60×80×8 upsampled dec3 input (38,400 B) is live together with the 60×80×8 output of
    // the depthwise conv that reads it, so no plan can be smaller than 76,800 B; the paper's
    // engine (no planning) needed 257 KB.
    assert!(p.peak_bytes >= 2 * 38_400, "peak {}", p.peak_bytes);
    assert!(p.peak_bytes < 100_000, "peak {}", p.peak_bytes);
}

/// A crafted file cannot make the runtime abort or wrap a size: tensors over the arena limit
/// (or whose byte size overflows) and inputs or outputs with no elements are errors at load.
#[test]
fn oversized_and_empty_tensors_are_refused_at_load() {
    let passthrough = |shape: &[usize]| graph(vec![act(shape, 1.0, 0)], vec![], 0, 0);
    for shape in [[1, 65535, 65535, 255], [1, usize::MAX / 2, 3, 1]] {
        let err = Model::from_graph(&passthrough(&shape)).unwrap_err().to_string();
        assert!(err.contains(&format!("over the {} bytes", nanou_engine::MAX_ARENA_BYTES)), "{shape:?}: {err}");
    }
    let err = Model::from_graph(&passthrough(&[1, 0, 80, 3])).unwrap_err().to_string();
    assert!(err.contains("has no elements"), "{err}");
    // A model-sized pass-through still loads.
    assert!(Model::from_graph(&passthrough(&[1, 60, 80, 3])).is_ok());
}
