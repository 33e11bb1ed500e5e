//! The split a model is scored on.

use std::path::Path;

use anyhow::{Context, bail};
use nanou_data::{Dataset, LoadOptions, Split};

/// `train`/`val`/`test`.
pub fn parse_split(s: &str) -> anyhow::Result<Split> {
    Split::ALL.into_iter().find(|sp| sp.dir_name() == s).with_context(|| format!("unknown split `{s}` (train, val or test)"))
}

/// Loads a split; an empty one is an error.
pub fn load_split(root: &Path, split: Split) -> anyhow::Result<Dataset> {
    let data = Dataset::open(root, split, &LoadOptions::default())
        .with_context(|| format!("loading the {} split of {}", split.dir_name(), root.display()))?;
    if data.is_empty() {
        bail!("the {} split of {} is empty", split.dir_name(), root.display());
    }
    Ok(data)
}
