//! read → write → read is lossless, on the reference models and on small hand-built graphs.

mod support;

use nanou_tflite::{
    Activation, Graph, OpKind, Operator, Padding, Pool2DOptions, read, read_file, validate, write,
};
use nanou_tflite::build::int8_activation;
use support::{model_path, small_graph};

fn round_trip(graph: &Graph) -> Graph {
    let bytes = write(graph).unwrap_or_else(|e| panic!("write: {e}"));
    read(&bytes).unwrap_or_else(|e| panic!("read back: {e}"))
}

#[test]
fn reference_models_round_trip_exactly() {
    for name in ["TinyAgri", "BotanicGarden"] {
        let graph = read_file(model_path(name)).unwrap();
        assert_eq!(round_trip(&graph), graph, "{name}");
    }
}

#[test]
fn writing_twice_gives_identical_bytes() {
    let graph = read_file(model_path("TinyAgri")).unwrap();
    let once = write(&graph).unwrap();
    let twice = write(&read(&once).unwrap()).unwrap();
    assert_eq!(once, twice);
}

#[test]
fn written_file_has_header_root_offset_then_identifier() {
    let graph = read_file(model_path("TinyAgri")).unwrap();
    let bytes = write(&graph).unwrap();
    assert_eq!(&bytes[4..8], b"TFL3");
    let root = u32::from_le_bytes(bytes[0..4].try_into().unwrap()) as usize;
    assert!(
        root >= 8 && root < bytes.len(),
        "root offset {root} of {}",
        bytes.len()
    );
}

#[test]
fn hand_built_graph_round_trips() {
    let graph = small_graph();
    validate(&graph).unwrap();
    assert_eq!(round_trip(&graph), graph);
}

#[test]
fn every_op_kind_round_trips_with_its_options() {
    let kinds = vec![
        OpKind::AveragePool2D(Pool2DOptions {
            padding: Padding::Same,
            stride_h: 3,
            stride_w: 1,
            filter_h: 3,
            filter_w: 5,
            activation: Activation::Relu6,
        }),
        OpKind::DepthwiseConv2D(nanou_tflite::DepthwiseConv2DOptions {
            padding: Padding::Valid,
            stride_h: 2,
            stride_w: 1,
            dilation_h: 2,
            dilation_w: 3,
            depth_multiplier: 2,
            activation: Activation::ReluN1To1,
        }),
        OpKind::Logistic,
        OpKind::FullyConnected {
            activation: Activation::Relu,
            keep_num_dims: true,
        },
        OpKind::Softmax { beta: 0.75 },
        OpKind::Add {
            activation: Activation::Relu6,
        },
        OpKind::Concatenation {
            axis: -1,
            activation: Activation::None,
        },
        OpKind::Reshape {
            new_shape: Some(vec![1, -1]),
        },
        OpKind::Reshape { new_shape: None },
        OpKind::Pad,
        OpKind::Quantize,
        OpKind::Dequantize,
    ];
    let graph = Graph {
        tensors: vec![
            int8_activation("x", &[1, 2, 2, 1], 1.0, 0),
            int8_activation("y", &[1, 2, 2, 1], 1.0, 0),
        ],
        operators: kinds
            .into_iter()
            .map(|kind| Operator {
                kind,
                inputs: vec![Some(0), None],
                outputs: vec![1],
            })
            .collect(),
        inputs: vec![0],
        outputs: vec![1],
        ..Graph::default()
    };
    assert_eq!(round_trip(&graph), graph);
}

#[test]
fn empty_graph_round_trips() {
    let graph = Graph::default();
    assert_eq!(round_trip(&graph), graph);
}

/// (builtin code, version) of every operator code in a file.
fn opcode_versions(bytes: &[u8]) -> Vec<(i32, i32)> {
    use planus::ReadAsRoot;
    let model = nanou_tflite::schema::ModelRef::read_as_root(bytes).unwrap();
    let mut v: Vec<(i32, i32)> = model
        .operator_codes()
        .unwrap()
        .unwrap()
        .iter()
        .map(|c| {
            let c = c.unwrap();
            let code = i32::from(c.deprecated_builtin_code().unwrap())
                .max(i32::from(c.builtin_code().unwrap()));
            (code, c.version().unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn opcode_versions_match_what_the_tflite_converter_declares() {
    // The converter wrote DEPTHWISE_CONV_2D v3, CONV_2D v3, MAX_POOL_2D v2 and
    // RESIZE_NEAREST_NEIGHBOR (half-pixel) v3 for these int8 models; the writer must agree.
    for name in ["TinyAgri", "BotanicGarden"] {
        let original = std::fs::read(model_path(name)).unwrap();
        let written = write(&read(&original).unwrap()).unwrap();
        assert_eq!(
            opcode_versions(&written),
            opcode_versions(&original),
            "{name}"
        );
    }
}

#[test]
fn operator_codes_are_deduplicated_and_buffer_0_is_empty() {
    use planus::ReadAsRoot;
    let graph = read_file(model_path("TinyAgri")).unwrap();
    let bytes = write(&graph).unwrap();
    let model = nanou_tflite::schema::ModelRef::read_as_root(&bytes).unwrap();
    assert_eq!(model.operator_codes().unwrap().unwrap().len(), 4);
    let buffers = model.buffers().unwrap().unwrap();
    let first = buffers.get(0).unwrap().unwrap();
    assert!(first.data().unwrap().is_none_or(|d| d.is_empty()));
    let subgraph = model.subgraphs().unwrap().unwrap().get(0).unwrap().unwrap();
    assert_eq!(subgraph.name().unwrap(), Some("main"));
    // Every constant buffer's data starts 4-byte aligned, so int32 biases can be read in place.
    for b in buffers.iter().skip(1) {
        if let Some(d) = b.unwrap().data().unwrap() {
            let at = d.as_ptr() as usize - bytes.as_ptr() as usize;
            assert_eq!(at % 4, 0, "buffer data at offset {at}");
        }
    }
}

#[test]
fn writing_a_dangling_tensor_index_is_an_error() {
    let mut graph = small_graph();
    graph.operators[1].inputs[0] = Some(99);
    let err = write(&graph).unwrap_err();
    assert_eq!(
        err.to_string(),
        "operator 1 (CONV_2D) input 0: tensor index 99 out of range (9 tensors)"
    );
    let mut graph = small_graph();
    graph.outputs = vec![9];
    assert!(
        write(&graph)
            .unwrap_err()
            .to_string()
            .contains("graph output 0")
    );
}
