//! The `nanou_manifest` metadata entry of an exported model, filled in from the export
//! (the typed contract, [`ModelMetadata`], lives in `nanou_tflite::contract`).

use nanou_kernels::quant::QuantParams;
use nanou_tflite::Metadata;
use nanou_tflite::contract::{
    INPUT_SHAPE, InputSpec, METADATA_FORMAT, METADATA_KEY, ModelMetadata, NORMALIZATION, OutputDomain, OutputSpec, RESIZE,
    THRESHOLD_RULE, ThresholdSpec,
};
use nanou_train::RunRecord;

pub use nanou_tflite::contract::Calibration;

/// What the metadata records besides the training run.
pub struct MetadataInputs<'a> {
    /// The training run.
    pub run: &'a RunRecord,
    /// Checkpoint the model came from.
    pub checkpoint: &'a str,
    /// Input quantization.
    pub input: QuantParams,
    /// Output quantization.
    pub output: QuantParams,
    /// Whether the output holds probabilities (LOGISTIC) rather than logits.
    pub sigmoid: bool,
    /// Smallest int8 output that is "traversable" (p > 0.5).
    pub min_positive: i16,
    /// Range source.
    pub calibration: &'a Calibration,
}

/// The metadata of an export.
pub fn model_metadata(m: &MetadataInputs<'_>) -> ModelMetadata {
    ModelMetadata {
        format: METADATA_FORMAT.into(),
        exporter: format!("nanou-export {}", env!("CARGO_PKG_VERSION")),
        checkpoint: m.checkpoint.into(),
        // A struct of plain fields: serializing it cannot fail.
        run: serde_json::to_value(m.run).expect("RunRecord serializes"),
        input: InputSpec {
            shape_nhwc: INPUT_SHAPE,
            normalization: NORMALIZATION.into(),
            resize: RESIZE.into(),
            scale: m.input.scale,
            zero_point: m.input.zero_point,
        },
        output: OutputSpec {
            domain: if m.sigmoid { OutputDomain::Probability } else { OutputDomain::Logit },
            scale: m.output.scale,
            zero_point: m.output.zero_point,
        },
        threshold: ThresholdSpec { probability: 0.5, rule: THRESHOLD_RULE.into(), min_positive: m.min_positive },
        calibration: m.calibration.clone(),
    }
}

/// The metadata entry.
pub fn metadata_entry(m: &MetadataInputs<'_>) -> Metadata {
    Metadata { name: METADATA_KEY.to_string(), data: model_metadata(m).to_json_bytes() }
}

/// Reads the metadata back from a graph's metadata, if present and valid.
pub fn read_metadata(graph: &nanou_tflite::Graph) -> Option<ModelMetadata> {
    ModelMetadata::read(graph)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> RunRecord {
        RunRecord {
            git_sha: "abc".into(),
            config: serde_json::json!({ "seed": 7 }),
            seed: 7,
            crate_versions: vec![("burn".into(), "0.22.1".into())],
            dataset_hash: "d1".into(),
            data_root: "data".into(),
            created_unix: 5,
        }
    }

    const QAT: &str = r#"{"calibration":{"source":"qat_observers"},"checkpoint":"ck.mpk","exporter":"nanou-export VERSION","format":"nanou-int8/1","input":{"normalization":"x = (rgb/255 - 0.5)/0.5","resize":"nanou_data::preprocess (area down / bilinear up)","scale":0.007843137718737125,"shape_nhwc":[1,60,80,3],"zero_point":0},"output":{"domain":"logit","scale":0.00390625,"zero_point":-128},"run":{"config":{"seed":7},"crate_versions":[["burn","0.22.1"]],"created_unix":5,"data_root":"data","dataset_hash":"d1","git_sha":"abc","seed":7},"threshold":{"min_positive":1,"probability":0.5,"rule":"traversable iff int8 output >= min_positive (p > 0.5)"}}"#;
    const PTQ: &str = r#"{"calibration":{"data":"d","images":3,"source":"ptq_val_split"},"checkpoint":"ck.mpk","exporter":"nanou-export VERSION","format":"nanou-int8/1","input":{"normalization":"x = (rgb/255 - 0.5)/0.5","resize":"nanou_data::preprocess (area down / bilinear up)","scale":0.007843137718737125,"shape_nhwc":[1,60,80,3],"zero_point":0},"output":{"domain":"probability","scale":0.00390625,"zero_point":-128},"run":{"config":{"seed":7},"crate_versions":[["burn","0.22.1"]],"created_unix":5,"data_root":"data","dataset_hash":"d1","git_sha":"abc","seed":7},"threshold":{"min_positive":1,"probability":0.5,"rule":"traversable iff int8 output >= min_positive (p > 0.5)"}}"#;

    /// The entry's exact bytes, so a change of the metadata every exported `.tflite` carries
    /// shows here. (Expected text: the output of the exporter before the typed contract, whose
    /// `json!` value sorts keys; scales are f32 widened to f64, 1/127.5 and 1/256.)
    #[test]
    fn metadata_entry_bytes_are_pinned() {
        let run = run();
        let ptq = Calibration::ValSplit { data: "d".into(), images: 3 };
        for (calibration, sigmoid, want) in [(Calibration::QatObservers, false, QAT), (ptq, true, PTQ)] {
            let m = MetadataInputs {
                run: &run,
                checkpoint: "ck.mpk",
                input: QuantParams { scale: 1.0 / 127.5, zero_point: 0 },
                output: QuantParams { scale: 1.0 / 256.0, zero_point: -128 },
                sigmoid,
                min_positive: 1,
                calibration: &calibration,
            };
            let entry = metadata_entry(&m);
            assert_eq!(entry.name, "nanou_manifest");
            let want = want.replace("VERSION", env!("CARGO_PKG_VERSION"));
            assert_eq!(String::from_utf8(entry.data).unwrap(), want);
            // And the typed reader gets back what was written.
            let graph = nanou_tflite::Graph { metadata: vec![metadata_entry(&m)], ..Default::default() };
            assert_eq!(read_metadata(&graph), Some(model_metadata(&m)));
        }
    }
}
