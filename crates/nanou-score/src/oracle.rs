//! Where the LiteRT oracle and the source checkout are.

use std::path::{Path, PathBuf};

/// The LiteRT oracle: an interpreter and the checkout's `tests/oracle/oracle.py`.
pub struct Oracle {
    /// Python with the pinned oracle packages.
    pub python: PathBuf,
    /// The oracle script.
    pub script: PathBuf,
}

/// Finds the oracle, or says every place it looked: the interpreter is `NANOU_ORACLE_PYTHON` if
/// set, else the `.venv` that `scripts/oracle-venv.sh` makes at the root of a checkout; the
/// checkouts tried are the one this binary was built in, then the one above the binary's
/// `target/` folder (a checkout moved or copied after its build).
pub fn find_oracle() -> Result<Oracle, String> {
    let mut roots = vec![workspace_root()];
    // target/<profile>/nanou → the checkout holding target/.
    if let Some(root) = std::env::current_exe().ok().and_then(|exe| exe.ancestors().nth(3).map(Path::to_path_buf)) {
        roots.push(root);
    }
    let env = std::env::var_os("NANOU_ORACLE_PYTHON").map(PathBuf::from);
    let mut looked = Vec::new();
    for root in &roots {
        let python = env.clone().unwrap_or_else(|| root.join(".venv/bin/python"));
        let script = root.join("tests/oracle/oracle.py");
        if python.exists() && script.is_file() {
            return Ok(Oracle { python, script });
        }
        looked.push(format!("{} with {}", python.display(), script.display()));
    }
    Err(format!("oracle venv absent (looked for {}; run scripts/oracle-venv.sh or set NANOU_ORACLE_PYTHON)", looked.join(", then ")))
}

/// The source checkout this crate was built from (holds `tests/oracle/oracle.py`): like the
/// CLI, it sits at `crates/<name>`, two levels below the root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}
