//! `nanou-compiled IN.npy OUT.npy`: runs the model compiled in by `nanou_macros::model!` (the
//! same expansion the firmware uses) over a batch of int8 NHWC inputs and writes the int8
//! outputs. Build with `NANOU_MODEL=/abs/model.tflite` to pick the model; without it the
//! TinyAgri reference model is compiled in. `nanou pipeline` uses this for its
//! "student INT8 compiled engine" row.

use std::path::Path;
use std::process::ExitCode;

use nanou_engine::npy::NpyArray;

mod compiled {
    nanou_macros::model!(env = "NANOU_MODEL", "../../tests/fixtures/models/TinyAgri.tflite");
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: nanou-compiled IN.npy OUT.npy (int8 inputs of {} values each)", compiled::INPUT_LEN);
        return ExitCode::from(2);
    };
    match run(Path::new(input), Path::new(output)) {
        Ok(n) => {
            let model = match env!("NANOU_COMPILED_MODEL") {
                "" => "the TinyAgri reference model",
                m => m,
            };
            eprintln!("compiled engine ({model}): {n} inputs → {output}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("nanou-compiled: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Runs every input of `input` through the compiled model; returns how many.
fn run(input: &Path, output: &Path) -> Result<usize, String> {
    let x = NpyArray::read(input).map_err(|e| format!("{}: {e}", input.display()))?;
    let x = x.as_i8().ok_or_else(|| format!("{}: expected an int8 array", input.display()))?;
    if x.is_empty() || x.len() % compiled::INPUT_LEN != 0 {
        return Err(format!(
            "{}: {} values is not a whole number of {}-value inputs for the compiled model",
            input.display(),
            x.len(),
            compiled::INPUT_LEN
        ));
    }
    let n = x.len() / compiled::INPUT_LEN;
    // The arena is static-sized; boxing keeps a large one off the main thread's stack.
    let mut arena = Box::new(compiled::Arena::new());
    let mut ys = vec![0i8; n * compiled::OUTPUT_LEN];
    for (xi, yi) in x.chunks_exact(compiled::INPUT_LEN).zip(ys.chunks_exact_mut(compiled::OUTPUT_LEN)) {
        let xi: &[i8; compiled::INPUT_LEN] = xi.try_into().map_err(|_| "input chunk".to_string())?;
        let yi: &mut [i8; compiled::OUTPUT_LEN] = yi.try_into().map_err(|_| "output chunk".to_string())?;
        compiled::predict(&mut arena, xi, yi).map_err(|e| format!("compiled model: {e:?}"))?;
    }
    NpyArray::from_i8(vec![n, compiled::OUTPUT_LEN], &ys).write(output).map_err(|e| format!("{}: {e}", output.display()))?;
    Ok(n)
}
