//! Reader: `.tflite` bytes → [`Graph`], with structural checks.
//!
//! planus verifies every access lazily, so each accessor result is propagated with a context
//! string; nothing here indexes unchecked, so malformed input gives an error, never a panic.

mod buffers;
mod operator;
mod tensor;

use std::path::Path;

use planus::ReadAsRoot;

use buffers::Buffers;

use crate::error::ReadError;
use crate::schema::{ModelRef, SubGraphRef};
use crate::{Graph, Metadata};

/// TFLite schema version this reader understands (`TFLITE_SCHEMA_VERSION`).
const SCHEMA_VERSION: u32 = 3;

/// Reads a `.tflite` model from memory.
///
/// Checks the `TFL3` identifier, flatbuffer integrity, a single subgraph, every index (buffer,
/// tensor, opcode), constant sizes, quantization array lengths and operator options. It does
/// not check operator semantics; call [`crate::validate`] for that.
pub fn read(bytes: &[u8]) -> Result<Graph, ReadError> {
    check_header(bytes)?;
    let model = ModelRef::read_as_root(bytes).map_err(|e| ReadError::flatbuffer("Model", e))?;
    let version = model
        .version()
        .map_err(|e| ReadError::flatbuffer("Model.version", e))?;
    if version != SCHEMA_VERSION {
        return Err(ReadError::Version { found: version });
    }
    let buffers = Buffers::new(&model)?;
    let subgraph = single_subgraph(&model)?;
    let tensors = tensor::read_tensors(&subgraph, &buffers)?;
    let operators = operator::read_operators(&model, &subgraph, tensors.len())?;
    let inputs = tensor::read_io(subgraph.inputs(), "SubGraph.inputs", tensors.len())?;
    let outputs = tensor::read_io(subgraph.outputs(), "SubGraph.outputs", tensors.len())?;
    let description = model
        .description()
        .map_err(|e| ReadError::flatbuffer("Model.description", e))?
        .unwrap_or_default()
        .to_string();
    let metadata = read_metadata(&model, &buffers)?;
    Ok(Graph {
        tensors,
        operators,
        inputs,
        outputs,
        description,
        metadata,
    })
}

/// Reads a `.tflite` file; errors name the path.
pub fn read_file(path: impl AsRef<Path>) -> Result<Graph, ReadError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read(&bytes).map_err(|e| ReadError::InFile {
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// Whether `path` is to be read as a TFLite model: its bytes 4..8 are the `TFL3` identifier,
/// or it is named `*.tflite` in any case (then a reader's error says what is wrong with it).
/// For verbs that take a model or a checkpoint: by content first, as images are read.
pub fn is_tflite_file(path: &Path) -> bool {
    let mut head = [0_u8; 8];
    let identified = std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)).is_ok() && &head[4..8] == b"TFL3";
    identified || path.extension().is_some_and(|e| e.eq_ignore_ascii_case("tflite"))
}

/// The root offset needs bytes 0..4 and the identifier bytes 4..8.
fn check_header(bytes: &[u8]) -> Result<(), ReadError> {
    if bytes.len() < 8 {
        return Err(ReadError::TooShort { len: bytes.len() });
    }
    if &bytes[4..8] != b"TFL3" {
        return Err(ReadError::BadIdentifier {
            found: String::from_utf8_lossy(&bytes[4..8]).into_owned(),
        });
    }
    Ok(())
}

fn single_subgraph<'a>(model: &ModelRef<'a>) -> Result<SubGraphRef<'a>, ReadError> {
    let subgraphs = model
        .subgraphs()
        .map_err(|e| ReadError::flatbuffer("Model.subgraphs", e))?
        .ok_or_else(|| ReadError::Missing {
            what: "Model.subgraphs".into(),
        })?;
    if subgraphs.len() != 1 {
        return Err(ReadError::SubgraphCount {
            count: subgraphs.len(),
        });
    }
    subgraphs
        .get(0)
        .ok_or(ReadError::SubgraphCount { count: 0 })?
        .map_err(|e| ReadError::flatbuffer("subgraph 0", e))
}

fn read_metadata(model: &ModelRef<'_>, buffers: &Buffers<'_>) -> Result<Vec<Metadata>, ReadError> {
    let Some(entries) = model
        .metadata()
        .map_err(|e| ReadError::flatbuffer("Model.metadata", e))?
    else {
        return Ok(Vec::new());
    };
    let mut out = Vec::with_capacity(entries.len());
    for (i, entry) in entries.iter().enumerate() {
        let context = || format!("metadata {i}");
        let entry = entry.map_err(|e| ReadError::flatbuffer(context(), e))?;
        let name = entry
            .name()
            .map_err(|e| ReadError::flatbuffer(context(), e))?
            .unwrap_or("");
        let buffer = entry
            .buffer()
            .map_err(|e| ReadError::flatbuffer(context(), e))?;
        let data = buffers.data(buffer)?.ok_or_else(|| ReadError::Missing {
            what: format!(
                "buffer {buffer} of metadata {i} '{name}' (only {} buffers)",
                buffers.len()
            ),
        })?;
        out.push(Metadata {
            name: name.to_string(),
            data: data.to_vec(),
        });
    }
    Ok(out)
}
