//! Writes seeded random-weight INT8 models (`nanou_engine::random_model`) as `.tflite`.
//!
//! ```text
//! cargo run -p nanou-engine --example random_models -- nano-u H W SEED OUT.tflite
//! cargo run -p nanou-engine --example random_models -- chain SEED OUT.tflite
//! cargo run -p nanou-engine --example random_models -- whole SEED OUT.tflite
//! ```
//! `nano-u` is the Nano-U topology at H×W (H a multiple of 12, W of 8), used for the
//! resolution-scaling measurements (`scripts/mcu-measure.sh OUT.tflite`); `chain` a random
//! streamable chain, `whole` one ending in an average pool (whole-tensor form), as committed in `crates/nanou-macros/tests/fixtures/`.

use std::process::ExitCode;

use nanou_engine::random_model::{nano_u, random_chain, random_whole_tensor};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |s: &str| s.parse::<u32>().map_err(|e| format!("`{s}` is not a number: {e}"));
    let graph = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["nano-u", h, w, seed, _] => (|| {
            let (h, w) = (num(h)? as usize, num(w)? as usize);
            if h == 0 || w == 0 || h % 12 != 0 || w % 8 != 0 {
                return Err(format!("nano-u needs H a multiple of 12 and W of 8, got {h}×{w}"));
            }
            Ok(nano_u(h, w, num(seed)?))
        })(),
        ["chain", seed, _] => num(seed).map(random_chain),
        ["whole", seed, _] => num(seed).map(random_whole_tensor),
        _ => Err("usage: random_models nano-u H W SEED OUT.tflite | chain SEED OUT.tflite | whole SEED OUT.tflite".into()),
    };
    let out = args.last().cloned().unwrap_or_default();
    let written = graph.and_then(|g| {
        let program = nanou_engine::lower(&g).map_err(|e| format!("lowering the model: {e}"))?;
        let bytes = nanou_tflite::write(&g).map_err(|e| format!("writing the model: {e}"))?;
        std::fs::write(&out, bytes).map_err(|e| format!("{out}: {e}"))?;
        Ok(nanou_engine::stream_plan::stream_plan(&program))
    });
    match written {
        Ok(sp) => {
            let form = if sp.pipeline.is_some() { "row pipeline" } else { "whole tensors" };
            eprintln!(
                "random_models: wrote {out}: compiled arena {} B ({form}), whole-tensor plan {} B",
                sp.compiled_arena_bytes(),
                sp.whole_tensor_peak_bytes
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("random_models: {e}");
            ExitCode::FAILURE
        }
    }
}
