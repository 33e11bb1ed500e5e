//! The Python interpreter of the oracle venv (LiteRT, numpy) that the differential tests run.

use std::path::PathBuf;

use crate::paths::workspace_root;

/// The oracle interpreter: `NANOU_ORACLE_PYTHON`, else the checkout's `.venv/bin/python`
/// (`scripts/oracle-venv.sh` makes it).
///
/// When the venv is missing, `NANOU_SKIP_ORACLE=1` skips: `None`, after a note naming `what`
/// (the test or check). Missing otherwise panics, and so does a `NANOU_ORACLE_PYTHON` that
/// names no file: a differential test that silently passes proves nothing.
pub fn oracle_python(what: &str) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("NANOU_ORACLE_PYTHON") {
        let p = PathBuf::from(p);
        assert!(
            p.exists(),
            "{what}: NANOU_ORACLE_PYTHON={} does not exist",
            p.display()
        );
        return Some(p);
    }
    let venv = workspace_root().join(".venv/bin/python");
    if venv.exists() {
        return Some(venv);
    }
    if std::env::var("NANOU_SKIP_ORACLE").as_deref() == Ok("1") {
        eprintln!(
            "note: {what} skipped: NANOU_SKIP_ORACLE=1 and no oracle at {}",
            venv.display()
        );
        return None;
    }
    panic!(
        "{what}: oracle interpreter {} not found; run scripts/oracle-venv.sh \
         (or set NANOU_ORACLE_PYTHON, or NANOU_SKIP_ORACLE=1 to skip)",
        venv.display()
    );
}
