//! nanou-engine: lowering, static memory planning and the host runtime for INT8 TFLite graphs.
//!
//! The pipeline is tract-shaped, each stage a function you can test alone:
//! `nanou_tflite::read` (parse) → [`lower()`] (op rules, IR → [`Program`]) → [`plan()`]
//! (→ [`ArenaPlan`]) → [`Model::run`].

pub mod codegen;
pub mod error;
pub mod exec;
pub mod lower;
pub mod npy;
pub mod ops;
#[cfg(feature = "parallel")]
mod parallel;
pub mod plan;
pub mod program;
pub mod random_model;
pub mod runtime;
pub mod simd_env;
pub mod stream_plan;

pub use error::{EngineError, Result};
pub use lower::lower;
pub use plan::{ArenaPlan, plan};
pub use program::{Buffer, BufferId, Program, Step, StepKind};
pub use runtime::{MAX_ARENA_BYTES, Model, TensorInfo};
pub use simd_env::apply_simd_env;
