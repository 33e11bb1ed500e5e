//! Helpers the crates' tests share, so that each is written once: where the Python oracle
//! interpreter is and when its absence skips a test ([`oracle`]), where the checkout's fixtures
//! are ([`paths`]), and the seeded generator for test data ([`rng`]).
//!
//! A dev-dependency only (`publish = false`). TFLite graphs for tests are built with
//! `nanou_tflite::build`, which the exporter uses too.

pub mod oracle;
pub mod paths;
pub mod rng;

pub use oracle::oracle_python;
pub use paths::{fixture, model_path, workspace_root};
pub use rng::Rng;
