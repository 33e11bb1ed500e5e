//! The reader sees every tensor exactly as LiteRT does: name, shape, type, quantization
//! (scales compared bit for bit) and constant bytes. Oracle: `tests/oracle/dump_tensors.py`.

mod support;

use std::process::Command;

use nanou_tflite::{Graph, Tensor, read_file};

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}

/// The same line format as `dump_tensors.py`.
fn line(index: usize, t: &Tensor) -> String {
    let join = |v: Vec<String>| v.join(" ");
    let (scales, zps, axis) = match &t.quant {
        Some(q) => (
            join(
                q.scale
                    .iter()
                    .map(|s| format!("{:08x}", s.to_bits()))
                    .collect(),
            ),
            join(q.zero_point.iter().map(i64::to_string).collect()),
            q.axis,
        ),
        None => (String::new(), String::new(), 0),
    };
    let data = t
        .data
        .as_ref()
        .map_or("-".to_string(), |d| format!("{:016x}", fnv1a(d)));
    format!(
        "{index}|{}|{}|{:?}|{scales}|{zps}|{axis}|{data}",
        t.name,
        join(t.shape.iter().map(usize::to_string).collect()),
        t.dtype
    )
}

fn check(name: &str) {
    let Some(python) = support::oracle_python(&format!("reader vs LiteRT on {name}")) else {
        return;
    };
    let path = support::model_path(name);
    let graph: Graph = read_file(&path).unwrap();
    let script = support::oracle_script("dump_tensors.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let expected = String::from_utf8(out.stdout).unwrap();
    let expected: Vec<&str> = expected.lines().collect();
    assert_eq!(expected.len(), graph.tensors.len(), "{name}: tensor count");
    for (i, t) in graph.tensors.iter().enumerate() {
        assert_eq!(line(i, t), expected[i], "{name}: tensor {i}");
    }
}

#[test]
fn tinyagri_tensors_match_litert() {
    check("TinyAgri");
}

#[test]
fn botanic_garden_tensors_match_litert() {
    check("BotanicGarden");
}
