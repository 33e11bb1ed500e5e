//! The macro reads `NANOU_MODEL` while expanding; re-exporting it as a rustc env makes cargo
//! recompile the crate whenever the model choice changes.
fn main() {
    println!("cargo:rerun-if-env-changed=NANOU_MODEL");
    let model = std::env::var("NANOU_MODEL").unwrap_or_default();
    println!("cargo:rustc-env=NANOU_COMPILED_MODEL={model}");
}
