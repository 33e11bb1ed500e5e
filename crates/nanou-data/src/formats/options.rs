//! What `nanou prepare` is asked to do: the source format, the class map, the options and the
//! parsers for their command-line forms. A file of their own so that `plan.rs` can read them
//! while `mod.rs` runs the plan, without the two files depending on each other.

use std::path::PathBuf;

use crate::split::DEFAULT_RATIOS;

/// A source dataset format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// BotanicGarden: LabelMe JSON polygons, or RGB colour masks with `road_colours`.
    BotanicGarden,
    /// TinyAgri: `…frame<N>.png` + `mask<N>.png`.
    TinyAgri,
    /// RUGD: colour annotations.
    Rugd,
    /// RELLIS-3D: id masks.
    Rellis,
    /// Generic `SRC/img/**` + `SRC/mask/**` with binary grey masks.
    Folder,
}

impl Format {
    /// All formats.
    pub const ALL: [Format; 5] = [
        Format::BotanicGarden,
        Format::TinyAgri,
        Format::Rugd,
        Format::Rellis,
        Format::Folder,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Format::BotanicGarden => "botanic-garden",
            Format::TinyAgri => "tinyagri",
            Format::Rugd => "rugd",
            Format::Rellis => "rellis",
            Format::Folder => "folder",
        }
    }

    /// True when masks carry classes that need a [`ClassMap`].
    pub fn has_classes(self) -> bool {
        matches!(self, Format::BotanicGarden | Format::Rugd | Format::Rellis)
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown format {s:?} (expected {})",
                    Format::ALL.map(Format::name).join(", ")
                )
            })
    }
}

/// Which class map to use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MapChoice {
    /// A built-in preset: `path-only` or `drivable`.
    Preset(String),
    /// A TOML or JSON map file.
    File(PathBuf),
}

impl std::str::FromStr for MapChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "path-only" | "drivable" => MapChoice::Preset(s.to_string()),
            _ => MapChoice::File(PathBuf::from(s)),
        })
    }
}

/// How to prepare a dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct PrepareOptions {
    /// The source format.
    pub format: Format,
    /// The class map (`None`: preset `path-only`); only for formats with classes.
    pub map: Option<MapChoice>,
    /// Resize images (area/bilinear) and masks (majority vote) to `(height, width)`.
    pub size: Option<(usize, usize)>,
    /// Warnings (non-binary masks, skipped shapes) become errors.
    pub strict: bool,
    /// Unknown classes and unpaired files become counted warnings.
    pub lenient: bool,
    /// Replace a non-empty output folder.
    pub force: bool,
    /// BotanicGarden colour-mask mode: these RGB colours are road.
    pub road_colours: Vec<[u8; 3]>,
    /// Raw mask value written for ignored pixels (not 0 or 255); `None` writes 0.
    pub ignore_value: Option<u8>,
    /// Train/val/test fractions, applied to whole sequences.
    pub ratios: [f64; 3],
}

impl PrepareOptions {
    /// Defaults for `format`: preset `path-only`, source resolution, 70/20/10.
    pub fn new(format: Format) -> Self {
        Self {
            format,
            map: None,
            size: None,
            strict: false,
            lenient: false,
            force: false,
            road_colours: Vec::new(),
            ignore_value: None,
            ratios: DEFAULT_RATIOS,
        }
    }
}

/// Parses `R,G,B` (decimal) into a colour.
pub fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let v: Vec<u8> = parts.iter().filter_map(|p| p.parse().ok()).collect();
    match v.as_slice() {
        [r, g, b] if parts.len() == 3 => Ok([*r, *g, *b]),
        _ => Err(format!("colour {s:?} is not R,G,B with values 0..=255")),
    }
}

/// Parses `HxW` (e.g. `60x80`) into `(height, width)`.
pub fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let (h, w) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} is not HxW"))?;
    match (h.trim().parse::<usize>(), w.trim().parse::<usize>()) {
        (Ok(h), Ok(w)) if h > 0 && w > 0 => {
            crate::limits::check_image_size("--size", w, h).map_err(|e| e.to_string())?;
            Ok((h, w))
        }
        _ => Err(format!("size {s:?} is not HxW with positive integers")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_options() {
        assert_eq!(parse_rgb("248,249,173"), Ok([248, 249, 173]));
        assert!(parse_rgb("248,249").is_err());
        assert!(parse_rgb("248,249,256").is_err());
        assert_eq!(parse_size("60x80"), Ok((60, 80)));
        assert!(parse_size("0x80").is_err());
        let e = parse_size("99999x99999").unwrap_err();
        assert!(e.contains("--size") && e.contains("16384"), "{e}");
        assert_eq!("rugd".parse::<Format>(), Ok(Format::Rugd));
        assert!(
            "voc"
                .parse::<Format>()
                .unwrap_err()
                .contains("botanic-garden")
        );
        assert_eq!(
            "drivable".parse::<MapChoice>(),
            Ok(MapChoice::Preset("drivable".into()))
        );
    }
}
