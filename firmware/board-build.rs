//! The build script of both QEMU board crates (each names it as `build` in its Cargo.toml):
//! puts the crate's `memory.x` on the linker path and bakes the default inference count in.
//!
//! `NANOU_INFERENCES` (default 1) is the count a run without a semihosting `inferences=N`
//! argument makes; `scripts/mcu-measure.sh` passes the argument and runs one ELF twice.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x to OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");

    let n: u32 = match env::var("NANOU_INFERENCES") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| panic!("NANOU_INFERENCES must be a positive integer, got {s:?}")),
        Err(_) => 1,
    };
    assert!(n > 0, "NANOU_INFERENCES must be at least 1");
    fs::write(
        out.join("inferences.rs"),
        format!("const INFERENCES: u32 = {n};\n"),
    )
    .expect("write inferences.rs");
    println!("cargo:rerun-if-env-changed=NANOU_INFERENCES");
    // The model the measurement script asks for; read by the workload once it is compiled in.
    println!("cargo:rerun-if-env-changed=NANOU_MODEL");
}
