//! Seeded random models compiled through the macro produce the host runtime's output byte for
//! byte: streamable chains (row-pipeline form) and chains ending in an average pool (whole-tensor
//! form), at the speed and at the size setting. The fixtures are written by
//! `cargo run -p nanou-engine --example random_models -- chain|whole SEED OUT.tflite`
//! (see `tests/fixtures/README.md`); the host runtime they are compared with is checked
//! against LiteRT in the engine's tests.

macro_rules! models {
    ($($name:ident => $file:literal, streamed: $streamed:literal;)*) => {
        $(mod $name {
            nanou_macros::model!($file);
            /// The same model with its upsamplings read through by their depthwise consumers.
            pub mod fused {
                nanou_macros::model!($file, fuse_upsampling = true);
            }
            /// The same model at the size setting (one kernel instance per kind).
            pub mod size {
                nanou_macros::model!($file, optimize = size);
            }
        })*

        #[test]
        fn random_models_compile_to_the_expected_form_and_match_the_host_runtime() {
            $(check(
                stringify!($name),
                $name::MODEL_TFLITE,
                $name::STREAMED == $streamed,
                |input, out| {
                    let mut arena = Box::new($name::Arena::new());
                    $name::predict(&mut arena, input.try_into().unwrap(), out.try_into().unwrap()).unwrap();
                    // Running again on the same arena must not depend on what it held.
                    let mut again = vec![0i8; out.len()];
                    $name::predict(&mut arena, input.try_into().unwrap(), (&mut again[..]).try_into().unwrap()).unwrap();
                    assert_eq!(&again[..], &out[..], "second run on a used arena");
                },
            );)*
        }

        #[test]
        fn random_models_at_the_size_setting_match_the_host_runtime() {
            $(check(
                concat!(stringify!($name), " (optimize = size)"),
                $name::MODEL_TFLITE,
                $name::size::STREAMED == $streamed && $name::size::ARENA_BYTES == $name::ARENA_BYTES,
                |input, out| {
                    let mut arena = Box::new($name::size::Arena::new());
                    $name::size::predict(&mut arena, input.try_into().unwrap(), out.try_into().unwrap()).unwrap();
                },
            );)*
        }

        #[test]
        fn random_models_with_fused_upsampling_match_the_host_runtime() {
            $(check(
                concat!(stringify!($name), " (fused upsampling)"),
                $name::MODEL_TFLITE,
                $name::fused::ARENA_BYTES <= $name::ARENA_BYTES,
                |input, out| {
                    let mut arena = Box::new($name::fused::Arena::new());
                    $name::fused::predict(&mut arena, input.try_into().unwrap(), out.try_into().unwrap()).unwrap();
                },
            );)*
            // Not vacuous: some of the chains do have an upsampling read through.
            let fused = [$($name::fused::ARENA_BYTES < $name::ARENA_BYTES),*];
            let n = fused.iter().filter(|&&f| f).count();
            eprintln!("{n} of {} random models read an upsampling through", fused.len());
            assert!(n > 0, "no random model exercises the fused upsampling");
        }
    };
}

models! {
    chain_1 => "tests/fixtures/chain_1.tflite", streamed: true;
    chain_2 => "tests/fixtures/chain_2.tflite", streamed: true;
    chain_3 => "tests/fixtures/chain_3.tflite", streamed: true;
    chain_4 => "tests/fixtures/chain_4.tflite", streamed: true;
    chain_5 => "tests/fixtures/chain_5.tflite", streamed: true;
    chain_6 => "tests/fixtures/chain_6.tflite", streamed: true;
    chain_7 => "tests/fixtures/chain_7.tflite", streamed: true;
    chain_8 => "tests/fixtures/chain_8.tflite", streamed: true;
    chain_9 => "tests/fixtures/chain_9.tflite", streamed: true;
    chain_10 => "tests/fixtures/chain_10.tflite", streamed: true;
    chain_11 => "tests/fixtures/chain_11.tflite", streamed: true;
    chain_12 => "tests/fixtures/chain_12.tflite", streamed: true;
    // Seeds whose chains put a pointwise conv's input in the shared scratch row (after a
    // resize, a depthwise conv and a regular conv's resize).
    chain_34 => "tests/fixtures/chain_34.tflite", streamed: true;
    chain_44 => "tests/fixtures/chain_44.tflite", streamed: true;
    chain_45 => "tests/fixtures/chain_45.tflite", streamed: true;
    // Seeds where a nearest upsampling feeds a 3×3 stride-1 depthwise conv (read through
    // with `fuse_upsampling = true`).
    chain_128 => "tests/fixtures/chain_128.tflite", streamed: true;
    chain_544 => "tests/fixtures/chain_544.tflite", streamed: true;
    chain_353 => "tests/fixtures/chain_353.tflite", streamed: true;
    chain_695 => "tests/fixtures/chain_695.tflite", streamed: true;
    chain_1454 => "tests/fixtures/chain_1454.tflite", streamed: true;
    whole_1 => "tests/fixtures/whole_1.tflite", streamed: false;
    whole_2 => "tests/fixtures/whole_2.tflite", streamed: false;
}

/// Runs `compiled` and the host runtime on three seeded inputs and compares.
fn check(name: &str, model: &[u8], form_ok: bool, compiled: impl Fn(&[i8], &mut [i8])) {
    assert!(form_ok, "{name}: compiled in the wrong form");
    let mut host = nanou_engine::Model::from_bytes(model).unwrap_or_else(|e| panic!("{name}: {e}"));
    let n_in: usize = host.input().shape.iter().product();
    let n_out: usize = host.output().shape.iter().product();
    let mut varied = false;
    for seed in [1u32, 0x9e37_79b9, 0x0bad_f00d] {
        let input = xorshift_bytes(seed, n_in);
        let (mut want, mut got) = (vec![0i8; n_out], vec![0i8; n_out]);
        host.run(&input, &mut want).unwrap();
        compiled(&input, &mut got);
        assert_eq!(got, want, "{name}, input seed {seed:#x}");
        varied |= want.iter().any(|&v| v != want[0]);
    }
    assert!(varied, "{name}: every output is constant, the comparison proves little");
}

fn xorshift_bytes(mut s: u32, n: usize) -> Vec<i8> {
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s >> 24) as u8 as i8
        })
        .collect()
}
