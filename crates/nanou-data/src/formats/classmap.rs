//! The binary class map as data: source class → traversable / not traversable / ignore.
//!
//! A map is a TOML or JSON file (presets live in `presets/maps/`):
//! ```toml
//! dataset = "rugd"                  # optional; must match --format when given
//! traversable = ["dirt", "gravel"]
//! not_traversable = ["grass", "tree"]
//! ignore = ["void"]
//! unlisted = "error"                # or "not_traversable" / "ignore": classes listed nowhere
//! ```
//! Classes are names: LabelMe labels for BotanicGarden, the names of the RUGD colour table and
//! the RELLIS-3D ontology (see [`super::tables`]) for those two.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use super::error::FormatError;
use crate::mask::IGNORE;

/// What a source class becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Label 1.
    Traversable,
    /// Label 0.
    NotTraversable,
    /// Label [`IGNORE`].
    Ignore,
}

impl Target {
    /// The label byte (0, 1 or [`IGNORE`]).
    pub fn label(self) -> u8 {
        match self {
            Target::Traversable => 1,
            Target::NotTraversable => 0,
            Target::Ignore => IGNORE,
        }
    }
}

/// A class map: listed classes plus the rule for classes it does not list.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassMap {
    /// Where the map came from (`preset rugd/path-only` or a file path), for messages.
    pub source_name: String,
    classes: BTreeMap<String, Target>,
    unlisted: Option<Target>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    dataset: Option<String>,
    #[allow(dead_code)] // informational only
    name: Option<String>,
    #[serde(default)]
    traversable: Vec<String>,
    #[serde(default)]
    not_traversable: Vec<String>,
    #[serde(default)]
    ignore: Vec<String>,
    unlisted: Option<String>,
}

/// Built-in presets: (dataset, preset name, TOML text).
const PRESETS: [(&str, &str, &str); 6] = [
    (
        "botanic-garden",
        "path-only",
        include_str!("../../../../presets/maps/botanic-garden-path-only.toml"),
    ),
    (
        "botanic-garden",
        "drivable",
        include_str!("../../../../presets/maps/botanic-garden-drivable.toml"),
    ),
    (
        "rugd",
        "path-only",
        include_str!("../../../../presets/maps/rugd-path-only.toml"),
    ),
    (
        "rugd",
        "drivable",
        include_str!("../../../../presets/maps/rugd-drivable.toml"),
    ),
    (
        "rellis",
        "path-only",
        include_str!("../../../../presets/maps/rellis-path-only.toml"),
    ),
    (
        "rellis",
        "drivable",
        include_str!("../../../../presets/maps/rellis-drivable.toml"),
    ),
];

impl ClassMap {
    /// The built-in preset `name` (`path-only` or `drivable`) of `dataset`.
    pub fn preset(dataset: &str, name: &str) -> Result<Self, FormatError> {
        let (_, _, text) = PRESETS
            .iter()
            .find(|(d, n, _)| *d == dataset && *n == name)
            .ok_or_else(|| FormatError::ClassMap {
                source_name: format!("preset {name}"),
                reason: format!("no such preset for {dataset} (presets: path-only, drivable)"),
            })?;
        Self::parse(text, false, &format!("preset {dataset}/{name}"), dataset)
    }

    /// Reads a map file: JSON if it ends in `.json`, else TOML.
    pub fn from_file(path: &Path, dataset: &str) -> Result<Self, FormatError> {
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => FormatError::ClassMap {
                source_name: path.display().to_string(),
                reason: "no such map file (give a TOML/JSON map, or a preset: path-only, drivable)".into(),
            },
            _ => FormatError::io(path, e),
        })?;
        let json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        Self::parse(&text, json, &path.display().to_string(), dataset)
    }

    /// Parses map text; `dataset` must match the file's `dataset` field when it has one.
    pub fn parse(
        text: &str,
        json: bool,
        source_name: &str,
        dataset: &str,
    ) -> Result<Self, FormatError> {
        let err = |reason: String| FormatError::ClassMap {
            source_name: source_name.to_string(),
            reason,
        };
        let file: MapFile = if json {
            serde_json::from_str(text).map_err(|e| err(e.to_string()))?
        } else {
            toml::from_str(text).map_err(|e| err(e.to_string()))?
        };
        if let Some(d) = &file.dataset
            && d != dataset
        {
            return Err(err(format!("is for dataset {d:?}, not {dataset:?}")));
        }
        let unlisted = match file.unlisted.as_deref() {
            None | Some("error") => None,
            Some("not_traversable") => Some(Target::NotTraversable),
            Some("ignore") => Some(Target::Ignore),
            Some(other) => {
                return Err(err(format!(
                    "unlisted = {other:?} (expected error, not_traversable or ignore)"
                )));
            }
        };
        let mut classes = BTreeMap::new();
        let lists = [
            (file.traversable, Target::Traversable),
            (file.not_traversable, Target::NotTraversable),
            (file.ignore, Target::Ignore),
        ];
        for (names, target) in lists {
            for n in names {
                if let Some(prev) = classes.insert(n.clone(), target) {
                    return Err(err(format!(
                        "class {n:?} is listed twice ({prev:?} and {target:?})"
                    )));
                }
            }
        }
        Ok(Self {
            source_name: source_name.to_string(),
            classes,
            unlisted,
        })
    }

    /// What `class` becomes; `None` when the map neither lists it nor has an `unlisted` rule.
    pub fn lookup(&self, class: &str) -> Option<Target> {
        self.classes.get(class).copied().or(self.unlisted)
    }

    /// Rejects listed names outside `known` (a typo would otherwise silently never match).
    pub fn check_names(&self, known: &[&str], dataset: &str) -> Result<(), FormatError> {
        let bad: Vec<&str> = self
            .classes
            .keys()
            .map(String::as_str)
            .filter(|n| !known.contains(n))
            .collect();
        if bad.is_empty() {
            return Ok(());
        }
        Err(FormatError::ClassMap {
            source_name: self.source_name.clone(),
            reason: format!(
                "{dataset} has no class {} (known: {})",
                bad.join(", "),
                known.join(", ")
            ),
        })
    }

    /// Classes mapped to traversable, sorted (for the summary and `prepare.json`).
    pub fn traversable(&self) -> Vec<&str> {
        self.classes
            .iter()
            .filter(|(_, t)| **t == Target::Traversable)
            .map(|(k, _)| k.as_str())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::tables::{RELLIS_IDS, RUGD_COLOURS};

    #[test]
    fn a_missing_map_file_names_the_presets() {
        let err = ClassMap::from_file(Path::new("nonsense"), "rugd").unwrap_err().to_string();
        assert!(err.contains("nonsense") && err.contains("path-only, drivable"), "{err}");
    }

    #[test]
    fn every_preset_parses_and_covers_its_class_table() {
        let rugd: Vec<&str> = RUGD_COLOURS.iter().map(|(n, _)| *n).collect();
        let rellis: Vec<&str> = RELLIS_IDS.iter().map(|(_, n)| *n).collect();
        for (dataset, name, _) in PRESETS {
            let m = ClassMap::preset(dataset, name).unwrap();
            let table = match dataset {
                "rugd" => &rugd,
                "rellis" => &rellis,
                _ => continue,
            };
            m.check_names(table, dataset).unwrap();
            for c in table {
                assert!(m.lookup(c).is_some(), "{dataset}/{name} misses {c}");
            }
        }
    }

    #[test]
    fn presets_follow_the_documented_traversable_sets() {
        let m = ClassMap::preset("rugd", "path-only").unwrap();
        assert_eq!(
            m.traversable(),
            vec!["asphalt", "concrete", "dirt", "gravel", "mulch", "sand"]
        );
        assert_eq!(m.lookup("void"), Some(Target::Ignore));
        let m = ClassMap::preset("botanic-garden", "path-only").unwrap();
        assert_eq!(m.traversable(), vec!["road"]);
        assert_eq!(m.lookup("grass"), Some(Target::NotTraversable));
        assert_eq!(m.lookup("unicorn"), None);
    }

    #[test]
    fn json_maps_with_unlisted_rule_and_errors() {
        let m = ClassMap::parse(
            r#"{"traversable": ["7"], "unlisted": "ignore"}"#,
            true,
            "t.json",
            "x",
        )
        .unwrap();
        assert_eq!(m.lookup("7"), Some(Target::Traversable));
        assert_eq!(m.lookup("8"), Some(Target::Ignore));
        let e = ClassMap::parse(
            "traversable = [\"a\"]\nignore = [\"a\"]",
            false,
            "t.toml",
            "x",
        )
        .unwrap_err();
        assert!(e.to_string().contains("listed twice"), "{e}");
        let e = ClassMap::parse("dataset = \"rugd\"", false, "t.toml", "rellis").unwrap_err();
        assert!(e.to_string().contains("not \"rellis\""), "{e}");
        let e = ClassMap::parse("traversible = []", false, "t.toml", "x").unwrap_err();
        assert!(e.to_string().contains("traversible"), "{e}");
    }
}
