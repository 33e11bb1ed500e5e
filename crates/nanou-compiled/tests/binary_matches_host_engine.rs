//! The compiled-engine binary (built with the default TinyAgri model) writes the host
//! runtime's outputs byte for byte, and rejects an input of the wrong size by name.

use std::process::Command;

use nanou_engine::Model;
use nanou_engine::npy::NpyArray;

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/models/TinyAgri.tflite");

/// A scratch folder, removed when the test ends (passing or not).
fn scratch(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("nanou-compiled-{name}-")).tempdir().unwrap()
}

#[test]
fn batch_output_equals_host_runtime() {
    let mut host = Model::load(MODEL).expect("reference model");
    let n_in: usize = host.input().shape.iter().product();
    let n_out: usize = host.output().shape.iter().product();
    let mut state = 0x2545_f491_u32;
    let xs: Vec<i8> = (0..3 * n_in)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state >> 24) as u8 as i8
        })
        .collect();
    let dir = scratch("batch");
    let (input, output) = (dir.path().join("x.npy"), dir.path().join("y.npy"));
    NpyArray::from_i8(vec![3, n_in], &xs).write(&input).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_nanou-compiled")).arg(&input).arg(&output).status().unwrap();
    assert!(status.success());
    let got = NpyArray::read(&output).unwrap().as_i8().unwrap();
    let mut want = vec![0i8; 3 * n_out];
    for (x, y) in xs.chunks(n_in).zip(want.chunks_mut(n_out)) {
        host.run(x, y).unwrap();
    }
    assert_eq!(got, want);
}

#[test]
fn wrong_input_size_is_a_clear_error() {
    let dir = scratch("bad");
    let input = dir.path().join("x.npy");
    NpyArray::from_i8(vec![7], &[0; 7]).write(&input).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_nanou-compiled")).arg(&input).arg(dir.path().join("y.npy")).output().unwrap();
    assert!(!out.status.success());
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("x.npy") && msg.contains("7 values"), "{msg}");
}
