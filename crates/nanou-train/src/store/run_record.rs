//! The run record every training artefact carries (SPEC §9.7: record what produced a model);
//! a run folder keeps it as `manifest.json`, the name older runs were written with.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use nanou_data::Sample;

use crate::config::TrainConfig;

/// Provenance of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// `git rev-parse HEAD` of the source tree (with `-dirty` if it had changes), or "unknown".
    pub git_sha: String,
    /// The full training configuration, as JSON.
    pub config: serde_json::Value,
    /// Seed of the run.
    pub seed: u64,
    /// Versions of the crates that define the numerics.
    pub crate_versions: Vec<(String, String)>,
    /// sha256 over the training and validation samples (names, pixels, labels).
    pub dataset_hash: String,
    /// Where the data came from.
    pub data_root: String,
    /// Creation time, seconds since the Unix epoch.
    pub created_unix: u64,
}

impl RunRecord {
    /// A record for a run of `config` on data hashed as `dataset_hash`.
    pub fn new(config: serde_json::Value, seed: u64, dataset_hash: String, data_root: String) -> Self {
        Self {
            git_sha: git_sha(),
            config,
            seed,
            crate_versions: vec![
                ("nanou-train".into(), env!("CARGO_PKG_VERSION").into()),
                ("burn".into(), "0.22.1".into()),
            ],
            dataset_hash,
            data_root,
            created_unix: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
}

/// Settings that `--resume` may change: a larger epoch limit extends a finished run, and a
/// run's config also holds the other phase's limit (one config serves both phases).
const RESUMABLE_CHANGES: [&str; 2] = ["teacher.epochs", "student.epochs"];

impl RunRecord {
    /// Why data hashed `dataset_hash` (from `data_root`) is not the data this run was trained
    /// on, if it is not.
    pub fn check_data(&self, dataset_hash: &str, data_root: &str) -> std::result::Result<(), String> {
        if self.dataset_hash == dataset_hash {
            return Ok(());
        }
        Err(format!(
            "it was trained on other data (dataset sha256 {} from {}; {} has {})",
            short(&self.dataset_hash),
            self.data_root,
            data_root,
            short(dataset_hash)
        ))
    }

    /// Why this run may not be resumed with `config` on data hashed `dataset_hash` (from
    /// `data_root`), if it may not: other data, or other settings than the epoch limits.
    pub fn check_resume(&self, config: &TrainConfig, dataset_hash: &str, data_root: &str) -> std::result::Result<(), String> {
        self.check_data(dataset_hash, data_root).map_err(|e| format!("{e}: resume with the same --data, or train into a new --out"))?;
        // The recorded config through today's type, so that fields added since take their defaults.
        let before = serde_json::from_value::<TrainConfig>(self.config.clone())
            .and_then(serde_json::to_value)
            .map_err(|e| format!("its recorded config does not parse: {e}"))?;
        let now = serde_json::to_value(config).map_err(|e| e.to_string())?;
        let mut differences = Vec::new();
        config_differences(&before, &now, "", &mut differences);
        if !differences.is_empty() {
            return Err(format!(
                "the config differs from the run's: {} (only the epoch limits may change on --resume; train other settings into a new --out)",
                differences.join("; ")
            ));
        }
        Ok(())
    }
}

fn short(hash: &str) -> &str {
    hash.get(..12).unwrap_or(hash)
}

/// `path: before → now` for every leaf where `before` and `now` differ, except [`RESUMABLE_CHANGES`].
fn config_differences(before: &serde_json::Value, now: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    use serde_json::Value;
    if RESUMABLE_CHANGES.contains(&path) {
        return;
    }
    match (before, now) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for k in keys {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                config_differences(a.get(k).unwrap_or(&Value::Null), b.get(k).unwrap_or(&Value::Null), &sub, out);
            }
        }
        _ if before != now => out.push(format!("{path} {before} → {now}")),
        _ => {}
    }
}

/// The source revision this binary was built from (asked of git at run time, from the crate's
/// own directory, so it names the checkout the code lives in).
fn git_sha() -> String {
    let dir = env!("CARGO_MANIFEST_DIR");
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(sha) => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if dirty { format!("{sha}-dirty") } else { sha }
        }
        None => "unknown".into(),
    }
}

/// sha256 over samples in order: name, sequence, image bits, mask.
pub fn dataset_hash<'a>(splits: impl IntoIterator<Item = &'a [Sample]>) -> String {
    let mut h = Sha256::new();
    for split in splits {
        h.update((split.len() as u64).to_le_bytes());
        for s in split {
            h.update(s.name.as_bytes());
            h.update([0]);
            h.update(s.sequence.as_bytes());
            h.update([0]);
            for v in &s.image {
                h.update(v.to_le_bytes());
            }
            h.update(&s.mask);
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(config: &TrainConfig) -> RunRecord {
        RunRecord::new(serde_json::to_value(config).unwrap(), config.seed, "a".repeat(64), "data/a".into())
    }

    #[test]
    fn resume_accepts_the_same_run_and_other_epoch_limits() {
        let c = TrainConfig::default();
        let m = manifest(&c);
        assert_eq!(m.check_resume(&c, &"a".repeat(64), "elsewhere"), Ok(()));
        let mut longer = c.clone();
        (longer.teacher.epochs, longer.student.epochs) = (c.teacher.epochs + 5, 1);
        assert_eq!(m.check_resume(&longer, &"a".repeat(64), "data/a"), Ok(()));
    }

    #[test]
    fn resume_names_other_data_and_every_changed_setting() {
        let c = TrainConfig::default();
        let m = manifest(&c);
        let e = m.check_resume(&c, &"b".repeat(64), "data/b").unwrap_err();
        assert!(e.contains("other data") && e.contains("data/a") && e.contains("data/b") && e.contains("aaaaaaaaaaaa"), "{e}");
        let mut other = c.clone();
        other.teacher.lr = 0.5;
        other.augment.hflip = 0.25;
        other.seed = 9;
        let e = m.check_resume(&other, &"a".repeat(64), "data/a").unwrap_err();
        assert!(e.contains("teacher.lr 0.004 → 0.5") && e.contains("augment.hflip 0.5 → 0.25") && e.contains("seed 42 → 9"), "{e}");
        assert!(!e.contains("epochs"), "{e}");
    }

    /// A record written before a config field existed compares as if it had the default.
    #[test]
    fn fields_added_since_the_run_take_their_defaults() {
        let c = TrainConfig::default();
        let mut m = manifest(&c);
        m.config.as_object_mut().unwrap().remove("bn_momentum");
        assert_eq!(m.check_resume(&c, &"a".repeat(64), "data/a"), Ok(()));
    }
}
