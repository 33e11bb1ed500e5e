//! Sets `cfg(nanou_dsp)` on targets with the Arm DSP extension (ARMv7E-M: Cortex-M4/M7), whose
//! SXTB16 and SMLAxy instructions the dual 16-bit lane paths use. (`target_feature = "dsp"` is
//! not visible to stable `cfg`, so the target name decides.)
fn main() {
    println!("cargo::rustc-check-cfg=cfg(nanou_dsp)");
    // Set by hand (scripts/mcu-measure.sh --per-op): see src/stream/per_op.rs.
    println!("cargo::rustc-check-cfg=cfg(nanou_per_op)");
    println!("cargo::rerun-if-env-changed=TARGET");
    let target = std::env::var("TARGET").unwrap_or_default();
    if target.starts_with("thumbv7em") {
        println!("cargo::rustc-cfg=nanou_dsp");
    }
}
