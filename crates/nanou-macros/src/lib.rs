//! Compile-time INT8 inference: `nanou_macros::model!("model.tflite")` reads a `.tflite` at
//! build time, lowers and plans it with `nanou-engine`, and expands to a static, heap-free,
//! `no_std` inference module that calls `nanou-kernels` (the crate using the macro must depend
//! on `nanou-kernels`).
//!
//! ```ignore
//! mod tinyagri { nanou_macros::model!("../../tests/fixtures/models/TinyAgri.tflite"); }
//! let mut arena = tinyagri::Arena::new();
//! tinyagri::predict(&mut arena, &input, &mut output)?;
//! ```
//! Forms:
//! - `model!("path")`: path relative to the using crate's `CARGO_MANIFEST_DIR`;
//! - `model!(env = "VAR", "path")`: the path in environment variable `VAR` at build time
//!   (e.g. set by a build script with `cargo:rustc-env`), else `"path"`;
//! - either form followed by `, fuse_upsampling = true`: 3×3 depthwise convs read nearest
//!   upsamplings through instead of holding upsampled rows (less RAM, a little more code and
//!   time; `nanou_engine::stream_plan::PipelineOptions`);
//! - `, optimize = speed|size` (after the path, in any order with `fuse_upsampling`): `speed`
//!   (the default) gives each layer shape its own const-generic kernel instance; `size` calls
//!   one run-time-parametrised instance per kernel kind, for the least flash
//!   (`nanou_engine::codegen::Optimize`; row pipelines only, whole-tensor models are the same
//!   either way).
//!
//! Expands to `ARENA_BYTES`, `STREAMED`, `INPUT_LEN`, `OUTPUT_LEN`, `OUTPUT_ROW_LEN`,
//! `OUTPUT_ROWS`, `INPUT_QUANT`, `OUTPUT_QUANT`, `STEPS`, `MODEL_TFLITE` (`include_bytes!`, so
//! editing the model rebuilds), `Arena`, `predict`, `predict_rows` (output handed to a closure
//! row by row) and `predict_rgb8`. A model that is one streamable chain (Nano-U) runs as a row
//! pipeline whose arena holds only line buffers (`STREAMED = true`); any other model runs
//! whole tensors over the static plan and also gets `predict_in_arena` (output borrowed from
//! the arena, no copy). Unsupported ops become a `compile_error!` naming the op and its index.

use proc_macro::TokenStream;
use std::path::PathBuf;
use std::str::FromStr;

use syn::parse::{Parse, ParseStream};
use syn::{LitStr, Token};

// The generator lives in the engine (`nanou_engine::codegen`), next to the planner it uses.
use nanou_engine::codegen;

#[cfg(test)]
mod expansion_tests;

/// Parsed macro input.
struct ModelArgs {
    env: Option<LitStr>,
    path: LitStr,
    fuse_upsampling: bool,
    optimize: codegen::Optimize,
}

impl Parse for ModelArgs {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let env = if input.peek(syn::Ident) {
            let key: syn::Ident = input.parse()?;
            if key != "env" {
                return Err(syn::Error::new(
                    key.span(),
                    "expected `env = \"VAR\",` or a path string",
                ));
            }
            input.parse::<Token![=]>()?;
            let var: LitStr = input.parse()?;
            input.parse::<Token![,]>()?;
            Some(var)
        } else {
            None
        };
        let path = input.parse()?;
        let (mut fuse_upsampling, mut optimize) = (false, codegen::Optimize::Speed);
        while input.peek(Token![,]) {
            input.parse::<Token![,]>()?;
            let key: syn::Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            if key == "fuse_upsampling" {
                fuse_upsampling = input.parse::<syn::LitBool>()?.value;
            } else if key == "optimize" {
                let how: syn::Ident = input.parse()?;
                optimize = match how.to_string().as_str() {
                    "speed" => codegen::Optimize::Speed,
                    "size" => codegen::Optimize::Size,
                    _ => return Err(syn::Error::new(how.span(), "expected `optimize = speed|size`")),
                };
            } else {
                return Err(syn::Error::new(key.span(), "expected `fuse_upsampling = true|false` or `optimize = speed|size` after the model path"));
            }
        }
        if !input.is_empty() {
            return Err(input.error("unexpected tokens after the model path"));
        }
        Ok(ModelArgs { env, path, fuse_upsampling, optimize })
    }
}

/// Expands to a static inference module for a `.tflite` file; see the crate docs.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    let args = syn::parse_macro_input!(input as ModelArgs);
    let span = args.path.span();
    let path = match resolve(&args) {
        Ok(p) => p,
        Err(msg) => return syn::Error::new(span, msg).to_compile_error().into(),
    };
    let src = match expand(&path, args.fuse_upsampling, args.optimize) {
        Ok(s) => s,
        Err(msg) => return syn::Error::new(span, msg).to_compile_error().into(),
    };
    TokenStream::from_str(&src).unwrap_or_else(|e| {
        let msg = format!(
            "nanou: generated code for {} does not parse: {e}",
            path.display()
        );
        syn::Error::new(span, msg).to_compile_error().into()
    })
}

/// The model file the arguments name, made absolute against the using crate's manifest.
fn resolve(args: &ModelArgs) -> Result<PathBuf, String> {
    let from_env = args
        .env
        .as_ref()
        .and_then(|v| std::env::var(v.value()).ok())
        .filter(|s| !s.is_empty());
    let rel = PathBuf::from(from_env.unwrap_or_else(|| args.path.value()));
    if rel.is_absolute() {
        return Ok(rel);
    }
    let dir = std::env::var("CARGO_MANIFEST_DIR")
        .map_err(|_| "nanou: CARGO_MANIFEST_DIR is not set".to_string())?;
    Ok(PathBuf::from(dir).join(rel))
}

/// Reads, parses and generates the module source for `path`.
fn expand(path: &std::path::Path, fuse_upsampling: bool, optimize: codegen::Optimize) -> Result<String, String> {
    let bytes = std::fs::read(path)
        .map_err(|e| format!("nanou: cannot read model {}: {e}", path.display()))?;
    let graph =
        nanou_tflite::read(&bytes).map_err(|e| format!("nanou: {}: {e}", path.display()))?;
    let options = codegen::CodegenOptions {
        model_path: Some(path.display().to_string()),
        pipeline: nanou_engine::stream_plan::PipelineOptions { fuse_upsampling },
        optimize,
    };
    Ok(codegen::generate(&graph, &options))
}
