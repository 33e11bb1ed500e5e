//! Outputs that replace an older file of their own kind only. `export --out` over last week's
//! model and `run --output` over an old `.npy` are the usual reruns; the same flag pointed by
//! mistake at a dataset's `split.json`, an image or a config would destroy it, so an existing
//! file whose first bytes are not the output's kind is refused before any work is lost.

use std::io::Read;
use std::path::Path;

use anyhow::bail;

/// What a command writes, known by the first bytes of a file.
pub struct Kind {
    /// As the error names it (".tflite model").
    pub name: &'static str,
    /// Whether a file starting with these bytes (up to 8) is one.
    pub starts: fn(&[u8]) -> bool,
}

/// A FlatBuffer with TFLite's file identifier.
pub const TFLITE: Kind = Kind { name: ".tflite model", starts: |h| h.get(4..8) == Some(b"TFL3") };

/// NumPy's `.npy` magic.
pub const NPY: Kind = Kind { name: ".npy array", starts: |h| h.starts_with(b"\x93NUMPY") };

/// Refuses `path` (the value of `flag`) if it exists and is not a `kind` file: a folder, a link
/// to one, a device or pipe, or a non-empty file of other content.
pub fn refuse_replacing_other(flag: &str, path: &Path, kind: &Kind) -> anyhow::Result<()> {
    let Ok(meta) = std::fs::metadata(path) else { return Ok(()) };
    if meta.is_dir() {
        bail!("{flag} {} is a folder: give the {} file's path", path.display(), kind.name);
    }
    if !meta.is_file() {
        // A device or a pipe: the atomic rename would replace it with a file.
        bail!("{flag} {} is not a regular file: give the {} file's path", path.display(), kind.name);
    }
    if meta.len() == 0 {
        return Ok(()); // an empty placeholder (`mktemp`) holds nothing to lose
    }
    let mut head = Vec::with_capacity(8);
    let read = std::fs::File::open(path).and_then(|f| f.take(8).read_to_end(&mut head));
    if read.is_err() || !(kind.starts)(&head) {
        bail!(
            "refusing to replace {flag} {}: it exists and is not a {} (only an older one is replaced); choose another path",
            path.display(),
            kind.name
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_file_of_the_kind_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let p = |n: &str| dir.path().join(n);
        std::fs::write(p("old.tflite"), b"\x18\0\0\0TFL3 rest of an old model").unwrap();
        std::fs::write(p("split.json"), b"{\"train\": []}").unwrap();
        std::fs::write(p("old.npy"), b"\x93NUMPY\x01\0 header").unwrap();
        std::fs::write(p("short"), b"TF").unwrap();
        std::fs::write(p("empty"), b"").unwrap();
        refuse_replacing_other("--out", &p("empty"), &TFLITE).unwrap();
        let err = refuse_replacing_other("--output", Path::new("/dev/null"), &NPY).unwrap_err().to_string();
        assert!(err.contains("not a regular file"), "{err}");
        refuse_replacing_other("--out", &p("old.tflite"), &TFLITE).unwrap();
        refuse_replacing_other("--out", &p("new.tflite"), &TFLITE).unwrap();
        refuse_replacing_other("--output", &p("old.npy"), &NPY).unwrap();
        for (path, kind) in [(p("split.json"), &TFLITE), (p("old.npy"), &TFLITE), (p("old.tflite"), &NPY), (p("short"), &TFLITE)] {
            let err = refuse_replacing_other("--out", &path, kind).unwrap_err().to_string();
            assert!(err.contains("refusing to replace") && err.contains(&path.display().to_string()), "{err}");
        }
        let err = refuse_replacing_other("--out", dir.path(), &TFLITE).unwrap_err().to_string();
        assert!(err.contains("is a folder"), "{err}");
    }
}
