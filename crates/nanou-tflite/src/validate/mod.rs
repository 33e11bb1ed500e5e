//! Semantic checks the INT8 engine relies on, beyond what the reader checks structurally.
//!
//! Order: tensor references, then every operator's rules in execution order (so the first
//! fault reported is the earliest one), then the graph's inputs, outputs and topological order.

mod ops;
mod shape;
mod site;

pub use site::Rules;

use crate::error::ValidateError;
use crate::{DType, Graph};

/// Checks that `graph` is an int8 model LiteRT and the engine run: int8 per-tensor activations,
/// per-op arity, types, quantization and shapes, valid graph inputs/outputs, and topological
/// operator order. Errors name the operator index, op name and tensor.
pub fn validate(graph: &Graph) -> Result<(), ValidateError> {
    validate_with(graph, Rules::LiteRt)
}

/// [`validate`] with the given rules.
pub fn validate_with(graph: &Graph, rules: Rules) -> Result<(), ValidateError> {
    check_references(graph)?;
    check_tensors(graph)?;
    for index in 0..graph.operators.len() {
        ops::check_operator(&site::OpSite::new(graph, index, rules))?;
    }
    check_graph_io(graph, rules)?;
    check_order(graph)
}

fn graph_error(problem: String) -> ValidateError {
    ValidateError::Graph { problem }
}

/// Every tensor index in the graph exists (a hand-built graph may not satisfy this).
fn check_references(graph: &Graph) -> Result<(), ValidateError> {
    let n = graph.tensors.len();
    for (i, op) in graph.operators.iter().enumerate() {
        let refs = op.inputs.iter().flatten().chain(op.outputs.iter());
        if let Some(bad) = refs.copied().find(|&t| t >= n) {
            return Err(ValidateError::Operator {
                operator: i,
                op: op.kind.name(),
                problem: format!("tensor index {bad} out of range ({n} tensors)"),
            });
        }
    }
    for (what, list) in [("input", &graph.inputs), ("output", &graph.outputs)] {
        if let Some(bad) = list.iter().copied().find(|&t| t >= n) {
            return Err(graph_error(format!(
                "graph {what} tensor {bad} out of range ({n} tensors)"
            )));
        }
    }
    Ok(())
}

/// What the reader guarantees for files, re-checked for graphs built in memory: constant sizes
/// match shapes, and quantization arrays agree with each other and with the shape.
fn check_tensors(graph: &Graph) -> Result<(), ValidateError> {
    for (i, t) in graph.tensors.iter().enumerate() {
        let problem = |p: String| graph_error(format!("tensor {i} '{}': {p}", t.name));
        if let Some(data) = &t.data
            && data.len() != t.byte_len()
        {
            return Err(problem(format!(
                "constant data is {} bytes, shape {:?} of {:?} needs {}",
                data.len(),
                t.shape,
                t.dtype,
                t.byte_len()
            )));
        }
        let Some(q) = &t.quant else { continue };
        if q.scale.is_empty() || q.scale.len() != q.zero_point.len() {
            return Err(problem(format!(
                "{} scales and {} zero points",
                q.scale.len(),
                q.zero_point.len()
            )));
        }
        if !q.is_per_tensor() && t.shape.get(q.axis) != Some(&q.scale.len()) {
            return Err(problem(format!(
                "{} per-channel scales do not match dimension {} of shape {:?}",
                q.scale.len(),
                q.axis,
                t.shape
            )));
        }
    }
    Ok(())
}

/// Graph inputs are non-constant tensors, int8 under [`Rules::LiteRt`], as are the outputs; both
/// lists are non-empty.
fn check_graph_io(graph: &Graph, rules: Rules) -> Result<(), ValidateError> {
    if graph.inputs.is_empty() || graph.outputs.is_empty() {
        return Err(graph_error(format!(
            "{} inputs and {} outputs; at least one of each is needed",
            graph.inputs.len(),
            graph.outputs.len()
        )));
    }
    for (what, list) in [("input", &graph.inputs), ("output", &graph.outputs)] {
        for &t in list {
            let tensor = &graph.tensors[t];
            if rules == Rules::LiteRt && tensor.dtype != DType::Int8 {
                return Err(graph_error(format!(
                    "{what} tensor {t} '{}' is {:?}; nanou runs int8 models only (float-only and uint8 models are unsupported)",
                    tensor.name, tensor.dtype
                )));
            }
            if what == "input" && tensor.data.is_some() {
                return Err(graph_error(format!(
                    "input tensor {t} '{}' is a constant",
                    tensor.name
                )));
            }
        }
    }
    Ok(())
}

/// Every operator input is a constant, a graph input or the output of an earlier operator;
/// no tensor is produced twice; every graph output is produced (or is a graph input).
fn check_order(graph: &Graph) -> Result<(), ValidateError> {
    let mut available: Vec<bool> = graph.tensors.iter().map(|t| t.data.is_some()).collect();
    for &t in &graph.inputs {
        available[t] = true;
    }
    for (i, op) in graph.operators.iter().enumerate() {
        let site = site::OpSite::new(graph, i, Rules::Ops);
        for t in op.inputs.iter().flatten().copied() {
            if !available[t] {
                return Err(site.tensor_error(
                    t,
                    "used before any operator produces it (operators must be in topological order)",
                ));
            }
        }
        for &t in &op.outputs {
            if available[t] {
                return Err(site.tensor_error(
                    t,
                    "already defined (a constant, a graph input or an earlier output)",
                ));
            }
            available[t] = true;
        }
    }
    for &t in &graph.outputs {
        if !available[t] {
            return Err(graph_error(format!(
                "output tensor {t} '{}' is never produced",
                graph.tensors[t].name
            )));
        }
    }
    Ok(())
}
