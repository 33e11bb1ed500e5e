//! The two reference models read and validate, and match facts known from the paper's export
//! (SPEC §5) and from LiteRT's `get_input_details`/`get_output_details` on the same files.

use nanou_testkit::model_path;
use nanou_tflite::{DType, Graph, OpKind, Padding, read_file, validate};

fn model(name: &str) -> Graph {
    read_file(model_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn count(graph: &Graph, name: &str) -> usize {
    graph
        .operators
        .iter()
        .filter(|op| op.kind.name() == name)
        .count()
}

fn check_common_facts(graph: &Graph) {
    assert_eq!(graph.operators.len(), 35);
    assert_eq!(count(graph, "DEPTHWISE_CONV_2D"), 14);
    assert_eq!(count(graph, "CONV_2D"), 15);
    assert_eq!(count(graph, "MAX_POOL_2D"), 3);
    assert_eq!(count(graph, "RESIZE_NEAREST_NEIGHBOR"), 3);

    assert_eq!(graph.inputs.len(), 1);
    let input = &graph.tensors[graph.inputs[0]];
    assert_eq!(input.shape, vec![1, 60, 80, 3]);
    assert_eq!(input.dtype, DType::Int8);
    let q = input.quant.as_ref().expect("input is quantized");
    assert_eq!(q.scale, vec![1.0 / 127.5]);
    assert_eq!(q.zero_point, vec![0]);

    assert_eq!(graph.outputs.len(), 1);
    let output = &graph.tensors[graph.outputs[0]];
    assert_eq!(output.shape, vec![1, 60, 80, 1]);
    assert_eq!(output.dtype, DType::Int8);

    // SPEC §5: pools are VALID 2×2, 2×2 and 3×2; resizes use half-pixel centres.
    let pools: Vec<(usize, usize)> = graph
        .operators
        .iter()
        .filter_map(|op| match &op.kind {
            OpKind::MaxPool2D(p) => {
                assert_eq!(p.padding, Padding::Valid);
                Some((p.filter_h, p.filter_w))
            }
            _ => None,
        })
        .collect();
    assert_eq!(pools, vec![(2, 2), (2, 2), (3, 2)]);
    for op in &graph.operators {
        if let OpKind::ResizeNearestNeighbor(r) = &op.kind {
            assert!(r.half_pixel_centers && !r.align_corners);
        }
    }
}

fn output_quant(graph: &Graph) -> (f32, i64) {
    let q = graph.tensors[graph.outputs[0]]
        .quant
        .as_ref()
        .expect("output is quantized");
    (q.scale[0], q.zero_point[0])
}

#[test]
fn tinyagri_reads_with_known_facts() {
    let graph = model("TinyAgri");
    check_common_facts(&graph);
    let (scale, zp) = output_quant(&graph);
    assert!((scale - 0.067_431_01).abs() < 1e-8, "scale {scale}");
    assert_eq!(zp, 0);
}

#[test]
fn botanic_garden_reads_with_known_facts() {
    let graph = model("BotanicGarden");
    check_common_facts(&graph);
    let (scale, zp) = output_quant(&graph);
    assert!((scale - 0.086_604_14).abs() < 1e-8, "scale {scale}");
    assert_eq!(zp, -35);
}

#[test]
fn reference_models_validate() {
    for name in ["TinyAgri", "BotanicGarden"] {
        validate(&model(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn constants_total_the_published_parameter_count() {
    // SPEC §2: 3,351 folded weights and biases plus six int32 resize sizes = 3,357.
    let graph = model("TinyAgri");
    let elements: usize = graph
        .tensors
        .iter()
        .filter(|t| t.data.is_some())
        .map(|t| t.len())
        .sum();
    assert_eq!(elements, 3_357);
}

#[test]
fn read_file_error_names_the_path() {
    let err = read_file("/nonexistent/model.tflite")
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/model.tflite"), "{err}");
}

#[test]
fn errors_convert_into_anyhow() {
    // CLI verbs return anyhow::Result, which needs Send + Sync + 'static errors.
    fn is_error<E: std::error::Error + Send + Sync + 'static>() {}
    is_error::<nanou_tflite::ReadError>();
    is_error::<nanou_tflite::ValidateError>();
    is_error::<nanou_tflite::WriteError>();
}
