//! The model metadata: the typed form of the `.tflite` entry named `nanou_manifest` (the key
//! stays, so models exported before keep reading) that the exporter writes and readers parse.

use nanou_kernels::quant::QuantParams;
use serde::{Deserialize, Serialize};

use super::tensors::{LOGISTIC_OUTPUT, OutputDomain};
use crate::Graph;

impl OutputDomain {
    /// The domain of `graph`'s output quantized with `out_q`: as its metadata declares, else
    /// probabilities iff `out_q` is [`LOGISTIC_OUTPUT`] (models from other exporters).
    pub fn of(graph: &Graph, out_q: QuantParams) -> Self {
        match ModelMetadata::read(graph) {
            Some(m) => m.output.domain,
            None if out_q == LOGISTIC_OUTPUT => Self::Probability,
            None => Self::Logit,
        }
    }
}

/// Name of the metadata entry holding the [`ModelMetadata`].
pub const METADATA_KEY: &str = "nanou_manifest";
/// [`ModelMetadata::format`] of this contract.
pub const METADATA_FORMAT: &str = "nanou-int8/1";
/// [`InputSpec::resize`]: how images of another size reach the input size.
pub const RESIZE: &str = "nanou_data::preprocess (area down / bilinear up)";
/// [`ThresholdSpec::rule`].
pub const THRESHOLD_RULE: &str = "traversable iff int8 output >= min_positive (p > 0.5)";

/// The `nanou_manifest` metadata entry: provenance, input rule, output meaning and threshold,
/// so a `.tflite` says how to feed it and how to read it (SPEC §9.1, §9.7).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelMetadata {
    /// [`METADATA_FORMAT`].
    pub format: String,
    /// `nanou-export <version>`.
    pub exporter: String,
    /// Checkpoint the model came from.
    pub checkpoint: String,
    /// The training run's provenance (`nanou_train::RunRecord`), kept as written.
    pub run: serde_json::Value,
    /// How to feed the model.
    pub input: InputSpec,
    /// What the output holds.
    pub output: OutputSpec,
    /// The traversability threshold, folded into the int8 domain.
    pub threshold: ThresholdSpec,
    /// Where the activation ranges came from.
    pub calibration: Calibration,
}

/// The input half of the metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputSpec {
    /// [`INPUT_SHAPE`](super::tensors::INPUT_SHAPE).
    pub shape_nhwc: [usize; 4],
    /// [`NORMALIZATION`](super::tensors::NORMALIZATION).
    pub normalization: String,
    /// [`RESIZE`].
    pub resize: String,
    /// Input quantization scale.
    pub scale: f32,
    /// Input quantization zero point.
    pub zero_point: i32,
}

/// The output half of the metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputSpec {
    /// Logits or probabilities.
    pub domain: OutputDomain,
    /// Output quantization scale.
    pub scale: f32,
    /// Output quantization zero point.
    pub zero_point: i32,
}

/// The threshold of the metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThresholdSpec {
    /// Probability threshold (0.5).
    pub probability: f64,
    /// [`THRESHOLD_RULE`].
    pub rule: String,
    /// Smallest int8 output that is "traversable".
    pub min_positive: i16,
}

/// How activation ranges were obtained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum Calibration {
    /// EMA observers of quantization-aware training.
    QatObservers,
    /// Post-training calibration over `images` images of the val split of `data`.
    #[serde(rename = "ptq_val_split")]
    ValSplit {
        /// Dataset root.
        data: String,
        /// Images seen.
        images: usize,
    },
}

impl ModelMetadata {
    /// The metadata as entry bytes. Written through a `serde_json::Value`, whose objects
    /// sort their keys: the byte order of every `.tflite` exported so far.
    pub fn to_json_bytes(&self) -> Vec<u8> {
        let value = serde_json::to_value(self).expect("string keys only, and non-finite floats become null");
        value.to_string().into_bytes()
    }

    /// The metadata of `graph`, if it has one that parses (one that does not is treated as
    /// absent, like a model from another exporter).
    pub fn read(graph: &Graph) -> Option<Self> {
        let entry = graph.metadata.iter().find(|m| m.name == METADATA_KEY)?;
        serde_json::from_slice(&entry.data).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Metadata;

    fn with_entry(data: &[u8]) -> Graph {
        Graph { metadata: vec![Metadata { name: METADATA_KEY.into(), data: data.to_vec() }], ..Default::default() }
    }

    #[test]
    fn domain_is_the_manifest_s_else_the_logistic_signature() {
        let other = QuantParams { scale: 0.1, zero_point: 3 };
        // No manifest: only TFLite's LOGISTIC quantization (1/256, −128) means probabilities.
        assert_eq!(OutputDomain::of(&Graph::default(), LOGISTIC_OUTPUT), OutputDomain::Probability);
        assert_eq!(OutputDomain::of(&Graph::default(), other), OutputDomain::Logit);
        // A manifest that does not parse counts as none.
        assert_eq!(OutputDomain::of(&with_entry(b"{"), LOGISTIC_OUTPUT), OutputDomain::Probability);
        // A manifest wins over the signature, both ways.
        let text = r#"{"calibration":{"source":"qat_observers"},"checkpoint":"c","exporter":"e","format":"nanou-int8/1",
            "input":{"normalization":"n","resize":"r","scale":0.5,"shape_nhwc":[1,60,80,3],"zero_point":0},
            "output":{"domain":"DOMAIN","scale":0.5,"zero_point":0},"run":{},
            "threshold":{"min_positive":1,"probability":0.5,"rule":"t"}}"#;
        let logit = with_entry(text.replace("DOMAIN", "logit").as_bytes());
        let probability = with_entry(text.replace("DOMAIN", "probability").as_bytes());
        assert_eq!(OutputDomain::of(&logit, LOGISTIC_OUTPUT), OutputDomain::Logit);
        assert_eq!(OutputDomain::of(&probability, other), OutputDomain::Probability);
    }
}
