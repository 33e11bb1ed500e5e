//! The macro-compiled reference models produce the host runtime's output byte for byte.
//!
//! The host runtime (`nanou_engine::Model`) is itself checked against LiteRT's reference
//! kernels in the engine's tests; agreeing with it here ties the compile-time path to the
//! same oracle.

mod tinyagri {
    nanou_macros::model!("../../tests/fixtures/models/TinyAgri.tflite");
}
mod tinyagri_fused {
    nanou_macros::model!("../../tests/fixtures/models/TinyAgri.tflite", fuse_upsampling = true);
}
mod tinyagri_size {
    nanou_macros::model!("../../tests/fixtures/models/TinyAgri.tflite", optimize = size);
}
mod tinyagri_fused_size {
    nanou_macros::model!("../../tests/fixtures/models/TinyAgri.tflite", optimize = size, fuse_upsampling = true);
}
mod botanic {
    nanou_macros::model!("../../tests/fixtures/models/BotanicGarden.tflite");
}

/// A deterministic int8 image covering the whole value range (xorshift32).
fn test_input<const N: usize>(seed: u32) -> [i8; N] {
    let mut s = seed;
    core::array::from_fn(|_| {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        (s >> 24) as u8 as i8
    })
}

fn host_output(model_bytes: &[u8], input: &[i8]) -> Vec<i8> {
    let mut m = nanou_engine::Model::from_bytes(model_bytes).expect("host runtime loads the model");
    let mut out = vec![0i8; m.output().shape.iter().product()];
    m.run(input, &mut out).expect("host runtime runs");
    out
}

#[test]
fn tinyagri_macro_matches_host_runtime_byte_for_byte() {
    let mut arena = Box::new(tinyagri::Arena::new());
    for seed in [1u32, 0xdead_beef] {
        let input: [i8; tinyagri::INPUT_LEN] = test_input(seed);
        let mut out = [0i8; tinyagri::OUTPUT_LEN];
        tinyagri::predict(&mut arena, &input, &mut out).expect("compiled model runs");
        assert_eq!(
            out.to_vec(),
            host_output(tinyagri::MODEL_TFLITE, &input),
            "seed {seed:#x}"
        );
        // Guard against a vacuous match (e.g. both saturated to one value).
        assert!(out.iter().any(|&v| v != out[0]), "output is constant");
    }
}

#[test]
fn tinyagri_with_fused_upsampling_matches_host_runtime_in_less_ram() {
    let mut arena = Box::new(tinyagri_fused::Arena::new());
    let input: [i8; tinyagri_fused::INPUT_LEN] = test_input(3);
    let mut out = [0i8; tinyagri_fused::OUTPUT_LEN];
    tinyagri_fused::predict(&mut arena, &input, &mut out).expect("compiled model runs");
    assert_eq!(out.to_vec(), host_output(tinyagri_fused::MODEL_TFLITE, &input));
    assert!(out.iter().any(|&v| v != out[0]), "output is constant");
    // The three upsamplings' 3-row buffers (20·16, 40·16, 80·8 B a row) become 2 source rows
    // (both arenas are constants of the expansion, so this is checked when the test compiles).
    const { assert!(tinyagri_fused::ARENA_BYTES + 3_500 < tinyagri::ARENA_BYTES) };
}

/// The size setting (one run-time-parametrised kernel per kind), alone and with the fused
/// upsampling, computes what the host runtime does.
#[test]
fn tinyagri_at_the_size_setting_matches_host_runtime_byte_for_byte() {
    for seed in [1u32, 0xdead_beef] {
        let input: [i8; tinyagri_size::INPUT_LEN] = test_input(seed);
        let want = host_output(tinyagri_size::MODEL_TFLITE, &input);
        let mut out = [0i8; tinyagri_size::OUTPUT_LEN];
        tinyagri_size::predict(&mut Box::new(tinyagri_size::Arena::new()), &input, &mut out).expect("compiled model runs");
        assert_eq!(out.to_vec(), want, "size, seed {seed:#x}");
        assert!(out.iter().any(|&v| v != out[0]), "output is constant");
        let mut out = [0i8; tinyagri_fused_size::OUTPUT_LEN];
        tinyagri_fused_size::predict(&mut Box::new(tinyagri_fused_size::Arena::new()), &input, &mut out).expect("compiled model runs");
        assert_eq!(out.to_vec(), want, "size with fused upsampling, seed {seed:#x}");
    }
    // Same plan as the speed setting: only the kernels differ.
    const { assert!(tinyagri_size::ARENA_BYTES == tinyagri::ARENA_BYTES) };
}

#[test]
fn botanic_garden_macro_matches_host_runtime_byte_for_byte() {
    let mut arena = Box::new(botanic::Arena::new());
    let input: [i8; botanic::INPUT_LEN] = test_input(7);
    let mut out = [0i8; botanic::OUTPUT_LEN];
    botanic::predict(&mut arena, &input, &mut out).expect("compiled model runs");
    assert_eq!(out.to_vec(), host_output(botanic::MODEL_TFLITE, &input));
}

#[test]
fn reference_models_run_as_row_pipelines_with_the_planned_arena() {
    for (bytes, arena, streamed) in [
        (tinyagri::MODEL_TFLITE, tinyagri::ARENA_BYTES, tinyagri::STREAMED),
        (botanic::MODEL_TFLITE, botanic::ARENA_BYTES, botanic::STREAMED),
    ] {
        let g = nanou_tflite::read(bytes).unwrap();
        let sp = nanou_engine::stream_plan::stream_plan(&nanou_engine::lower(&g).unwrap());
        assert!(streamed, "Nano-U is one chain");
        assert_eq!(arena, sp.compiled_arena_bytes());
        // Streamed, no tensor is whole: the arena must be well below the whole-tensor peak
        // (two 60×80×8 tensors, 76,800 B).
        assert!(3 * arena < sp.whole_tensor_peak_bytes, "{sp}");
    }
}

#[test]
fn row_sink_sees_the_output_rows_in_order() {
    let mut arena = Box::new(tinyagri::Arena::new());
    let input: [i8; tinyagri::INPUT_LEN] = test_input(3);
    let mut copied = [0i8; tinyagri::OUTPUT_LEN];
    tinyagri::predict(&mut arena, &input, &mut copied).unwrap();
    let mut rows = Vec::new();
    let mut next = 0;
    tinyagri::predict_rows(&mut arena, &input, |r, row| {
        assert_eq!(r, next);
        next += 1;
        rows.extend_from_slice(row);
    })
    .unwrap();
    assert_eq!(next, tinyagri::OUTPUT_ROWS);
    assert_eq!(rows, copied.to_vec());
}

#[test]
fn rgb8_entry_point_uses_the_host_preprocessing_path() {
    // With scale 1/127.5 every RGB value lands within 1e-4 of a rounding tie, so any other
    // float expression would flip inputs by 1 LSB: the device must quantize like nanou-data.
    let mut rgb = [0u8; tinyagri::INPUT_LEN];
    rgb.iter_mut()
        .enumerate()
        .for_each(|(i, v)| *v = (i * 37 % 256) as u8);
    let host_q = nanou_data::preprocess::quantize_input(&rgb, tinyagri::INPUT_QUANT);
    let (mut a, mut b) = ([0i8; tinyagri::OUTPUT_LEN], [0i8; tinyagri::OUTPUT_LEN]);
    let mut arena = Box::new(tinyagri::Arena::new());
    tinyagri::predict_rgb8(&mut arena, &rgb, &mut a).unwrap();
    tinyagri::predict(&mut arena, &host_q.try_into().unwrap(), &mut b).unwrap();
    assert_eq!(a, b);
}
