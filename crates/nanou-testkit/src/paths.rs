//! Paths in the checkout, independent of the crate a test runs in.

use std::path::{Path, PathBuf};

/// The checkout's root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

/// `tests/fixtures/<rel>` in the checkout.
pub fn fixture(rel: &str) -> PathBuf {
    workspace_root().join("tests/fixtures").join(rel)
}

/// The reference model `tests/fixtures/models/<name>.tflite`.
pub fn model_path(name: &str) -> PathBuf {
    fixture(&format!("models/{name}.tflite"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixtures_are_found_from_any_crate() {
        assert!(workspace_root().join("Cargo.lock").is_file());
        assert!(model_path("TinyAgri").is_file());
    }
}
