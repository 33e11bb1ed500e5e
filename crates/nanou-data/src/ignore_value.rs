//! The ignore value a dataset declares in `prepare.json` (written by `nanou prepare`).
//!
//! `nanou prepare --ignore-value V` writes pixels the class map sends to *ignore* as raw value
//! `V` and records `"mask_values": {"ignore": V}`; without the option it records 0, because
//! those pixels were then written as *not traversable* and nothing in the masks is ignorable.
//! The loader reads the declaration so that `V` becomes label 255 (ignored by the loss and the
//! metrics) without every caller having to repeat `--ignore-value`.

use std::path::Path;

use crate::error::DataError;
use crate::formats::plan::PREPARE_FILE;

/// The raw ignore value declared by `ROOT/prepare.json`, if the file exists and declares one
/// (1..=254). A missing file, a missing `mask_values.ignore` or a declared 0 give `None`.
pub fn declared_ignore_value(root: &Path) -> Result<Option<u8>, DataError> {
    let path = root.join(PREPARE_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| DataError::io(&path, e))?;
    let bad = |reason: String| DataError::InvalidParameter {
        field: "prepare.json mask_values.ignore",
        reason: format!("{}: {reason}", path.display()),
    };
    let side: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let value = match side.get("mask_values").and_then(|m| m.get("ignore")) {
        None | Some(serde_json::Value::Null) => return Ok(None),
        Some(v) => v,
    };
    match value.as_u64() {
        Some(0) => Ok(None),
        Some(v @ 1..=254) => Ok(Some(v as u8)),
        _ => Err(bad(format!("{value} is not an ignore value (0 = none, or 1..=254)"))),
    }
}

/// The ignore value to load with: the caller's explicit choice, else the declared one. An
/// explicit value that contradicts the declaration is an error, because the declared value's
/// pixels would otherwise be thresholded into a class.
pub fn effective_ignore_value(root: &Path, explicit: Option<u8>) -> Result<Option<u8>, DataError> {
    let declared = declared_ignore_value(root)?;
    match (explicit, declared) {
        (Some(e), Some(d)) if e != d => Err(DataError::InvalidParameter {
            field: "ignore_value",
            reason: format!(
                "{} declares ignore value {d} but {e} was requested; drop the option or re-run prepare",
                root.join(PREPARE_FILE).display()
            ),
        }),
        (Some(e), _) => Ok(Some(e)),
        (None, d) => Ok(d),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root_with(json: &str) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(PREPARE_FILE), json).unwrap();
        dir
    }

    #[test]
    fn declared_value_is_read_and_zero_means_none() {
        assert_eq!(declared_ignore_value(root_with(r#"{"mask_values": {"ignore": 7}}"#).path()).unwrap(), Some(7));
        assert_eq!(declared_ignore_value(root_with(r#"{"mask_values": {"ignore": 0}}"#).path()).unwrap(), None);
        assert_eq!(declared_ignore_value(tempfile::tempdir().unwrap().path()).unwrap(), None);
    }

    #[test]
    fn class_values_and_garbage_are_errors_naming_the_file() {
        for json in [r#"{"mask_values": {"ignore": 255}}"#, r#"{"mask_values": {"ignore": "x"}}"#, "{"] {
            let dir = root_with(json);
            let err = declared_ignore_value(dir.path()).unwrap_err().to_string();
            assert!(err.contains("prepare.json"), "{json}: {err}");
        }
    }

    #[test]
    fn explicit_value_must_agree_with_the_declaration() {
        let dir = root_with(r#"{"mask_values": {"ignore": 7}}"#);
        assert_eq!(effective_ignore_value(dir.path(), None).unwrap(), Some(7));
        assert_eq!(effective_ignore_value(dir.path(), Some(7)).unwrap(), Some(7));
        assert!(effective_ignore_value(dir.path(), Some(9)).unwrap_err().to_string().contains("declares ignore value 7"));
    }
}
