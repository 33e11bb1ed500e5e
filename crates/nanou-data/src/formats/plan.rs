//! A discovered source and its conversion into the canonical layout.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use nanou_io::{IfOccupied, StagedDir};
use rayon::prelude::*;

use super::classmap::ClassMap;
use super::convert::{Rules, convert, decode};
use super::error::FormatError;
use super::source::{Annotation, Discovery, Item};
use super::tables::{RELLIS_IDS, RUGD_COLOURS};
use super::{Format, MapChoice, PrepareOptions, botanic, folder, rellis, rugd, tinyagri};
use crate::error::DataError;
use crate::image_file::read_image;
use crate::limits::check_image_size;
use crate::layout::{IMG_DIR, MANIFEST_FILE, MASK_DIR};
use crate::manifest::{MANIFEST_VERSION, ManifestEntry, SplitManifest, assign_files, sha256_hex};
use crate::mask::IGNORE;
use crate::preprocess::{resize_mask, resize_rgb};
use crate::split::Split;

/// The side file describing a prepared dataset.
pub const PREPARE_FILE: &str = "prepare.json";
/// How many examples an error or warning lists.
const EXAMPLES: usize = 5;

/// A source dataset ready to convert: paired items, rules and the warnings so far.
#[derive(Debug)]
pub struct Plan {
    src: PathBuf,
    opts: PrepareOptions,
    items: Vec<Item>,
    rules: Rules,
    warnings: Vec<String>,
}

/// What `prepare` wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct PrepareSummary {
    /// Output folder.
    pub out: PathBuf,
    /// Frames per split (train, val, test).
    pub frames: [usize; 3],
    /// Sequences per split.
    pub sequences: [usize; 3],
    /// Fraction of non-ignored pixels that are traversable.
    pub traversable_fraction: f64,
    /// Pixels labelled ignore (written as the ignore value, or 0).
    pub ignored_pixels: u64,
    /// Counted warnings (lenient skips, thresholded masks, skipped shapes).
    pub warnings: Vec<String>,
    /// Where `--force` moved the previous output (it is never deleted).
    pub previous: Option<PathBuf>,
}

impl std::fmt::Display for PrepareSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a, b, c] = self.frames;
        let [sa, sb, sc] = self.sequences;
        write!(
            f,
            "prepared {} frames into {}: train {a} ({sa} seq), val {b} ({sb} seq), test {c} ({sc} seq); \
             {:.1}% traversable, {} ignored pixels, {} warning(s)",
            a + b + c,
            self.out.display(),
            100.0 * self.traversable_fraction,
            self.ignored_pixels,
            self.warnings.len()
        )?;
        match &self.previous {
            Some(p) => write!(f, "; the previous {} is kept as {}", self.out.display(), p.display()),
            None => Ok(()),
        }
    }
}

/// A warning when a split has no frames, which `train` (train, val) or `eval` (test) would
/// refuse: `ratios` are those the splits were assigned by here (`None`: the source's own).
fn empty_splits(frames: &[usize; 3], sequences: usize, ratios: Option<[f64; 3]>) -> Option<String> {
    let empty: Vec<&str> = Split::ALL.iter().filter(|sp| frames[**sp as usize] == 0).map(|sp| sp.dir_name()).collect();
    if empty.is_empty() || sequences == 0 {
        return None;
    }
    let why = match ratios {
        Some(r) if sequences < r.iter().filter(|&&x| x > 0.0).count() => {
            format!("the source's {sequences} sequence(s) cannot fill every split, since a sequence is never divided; give it more sequences")
        }
        Some(_) => "its split ratio is 0".to_string(),
        None => "the source's own split has no frames there".to_string(),
    };
    Some(format!("{} empty: {why} (`nanou train` needs train and val, `nanou eval` test)", empty.join(" and ")))
}

fn examples<T: AsRef<Path>>(paths: &[T]) -> Vec<String> {
    paths
        .iter()
        .take(EXAMPLES)
        .map(|p| p.as_ref().display().to_string())
        .collect()
}

fn class_map(opts: &PrepareOptions) -> Result<Option<ClassMap>, FormatError> {
    let dataset = opts.format.name();
    if !opts.format.has_classes() || !opts.road_colours.is_empty() {
        if opts.map.is_some() {
            return Err(FormatError::InvalidOption {
                field: "--map",
                reason: format!(
                    "{dataset} masks are binary{}; a class map does not apply",
                    if opts.road_colours.is_empty() {
                        ""
                    } else {
                        " (colour-mask mode)"
                    }
                ),
            });
        }
        return Ok(None);
    }
    let map = match &opts.map {
        None => ClassMap::preset(dataset, "path-only")?,
        Some(MapChoice::Preset(p)) => ClassMap::preset(dataset, p)?,
        Some(MapChoice::File(f)) => ClassMap::from_file(f, dataset)?,
    };
    let known: Vec<&str> = match opts.format {
        Format::Rugd => RUGD_COLOURS.iter().map(|(n, _)| *n).collect(),
        Format::Rellis => RELLIS_IDS.iter().map(|(_, n)| *n).collect(),
        _ => return Ok(Some(map)), // LabelMe labels are free text
    };
    map.check_names(&known, dataset)?;
    Ok(Some(map))
}

fn validate(opts: &PrepareOptions) -> Result<(), FormatError> {
    if opts.strict && opts.lenient {
        return Err(FormatError::InvalidOption {
            field: "--strict/--lenient",
            reason: "choose one".into(),
        });
    }
    if !opts.road_colours.is_empty() && opts.format != Format::BotanicGarden {
        return Err(FormatError::InvalidOption {
            field: "--road-color",
            reason: "only botanic-garden has colour masks".into(),
        });
    }
    if let Some(v) = opts.ignore_value
        && (v == 0 || v == 255)
    {
        return Err(FormatError::InvalidOption {
            field: "--ignore-value",
            reason: format!("{v} is a class value; use 1..=254"),
        });
    }
    if let Some((h, w)) = opts.size {
        check_image_size("--size", w, h)?;
    }
    let r = opts.ratios;
    if r.iter().any(|x| !(0.0..=1.0).contains(x)) || r.iter().sum::<f64>() <= 0.0 {
        return Err(FormatError::InvalidOption {
            field: "ratios",
            reason: format!("{r:?}"),
        });
    }
    Ok(())
}

fn discover(src: &Path, opts: &PrepareOptions) -> Result<Discovery, FormatError> {
    match opts.format {
        Format::BotanicGarden if opts.road_colours.is_empty() => botanic::discover_labelme(src),
        Format::BotanicGarden => botanic::discover_colour(src),
        Format::TinyAgri => tinyagri::discover(src),
        Format::Rugd => rugd::discover(src),
        Format::Rellis => rellis::discover(src),
        Format::Folder => folder::discover(src, "folder", Annotation::Binary, false),
    }
}

/// Unpaired files: errors, or skipped with a warning under `lenient`.
fn unmatched(d: &Discovery, lenient: bool, warnings: &mut Vec<String>) -> Result<(), FormatError> {
    let cases = [
        (&d.images_without_annotation, "image(s) without annotation"),
        (&d.annotations_without_image, "annotation(s) without image"),
    ];
    for (files, what) in cases {
        if files.is_empty() {
            continue;
        }
        let e = FormatError::Unmatched {
            count: files.len(),
            what,
            examples: examples(files),
        };
        if !lenient {
            return Err(e);
        }
        warnings.push(format!(
            "skipped {} {what}, e.g. {}",
            files.len(),
            examples(files).join(", ")
        ));
    }
    Ok(())
}

impl Plan {
    /// Validates `opts`, resolves the class map and discovers `src`.
    pub fn new(src: &Path, opts: &PrepareOptions) -> Result<Self, FormatError> {
        validate(opts)?;
        let map = class_map(opts)?;
        let d = discover(src, opts)?;
        let mut warnings = Vec::new();
        unmatched(&d, opts.lenient, &mut warnings)?;
        if d.items.is_empty() {
            return Err(FormatError::Layout {
                path: src.to_path_buf(),
                format: opts.format.name(),
                reason: "no image/annotation pairs".into(),
            });
        }
        let rules = Rules::new(map, opts.road_colours.clone());
        Ok(Self {
            src: src.to_path_buf(),
            opts: opts.clone(),
            items: d.items,
            rules,
            warnings,
        })
    }

    /// Number of image/annotation pairs to convert.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Always false: a plan has at least one pair.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Distinct sequences.
    pub fn sequences(&self) -> usize {
        self.items
            .iter()
            .map(|i| &i.sequence)
            .collect::<BTreeSet<_>>()
            .len()
    }

    /// Converts every pair and writes `out` (all or nothing); `on_item` ticks per pair.
    pub fn execute(
        self,
        out: &Path,
        on_item: &(dyn Fn() + Sync),
    ) -> Result<PrepareSummary, FormatError> {
        // All or nothing: built beside `out`, renamed into place; `--force` sets the old aside.
        let if_occupied = if self.opts.force { IfOccupied::SetAside } else { IfOccupied::Refuse };
        let staging = StagedDir::new(out, if_occupied).map_err(|e| match e {
            nanou_io::Error::Occupied { path } => FormatError::OutputExists { path },
            e => DataError::from(e).into(),
        })?;
        let root = staging.path();
        for sp in Split::ALL {
            for sub in [IMG_DIR, MASK_DIR] {
                let d = root.join(sp.dir_name()).join(sub);
                std::fs::create_dir_all(&d).map_err(|e| FormatError::io(&d, e))?;
            }
        }
        let seqs: Vec<&str> = self.items.iter().map(|i| i.sequence.as_str()).collect();
        // A source that comes split keeps its split; otherwise whole sequences are assigned.
        let splits = match self.items.iter().map(|i| i.split).collect::<Option<Vec<_>>>() {
            Some(given) => given,
            None => assign_files(&seqs, self.opts.ratios),
        };
        let names = output_stems(&self.items)?;
        let results: Vec<Written> = (0..self.items.len())
            .into_par_iter()
            .map(|i| {
                let w = self.write_one(root, &self.items[i], &names[i], splits[i])?;
                on_item();
                Ok(w)
            })
            .collect::<Result<_, FormatError>>()?;
        let mut warnings = self.warnings.clone();
        self.check_counts(&results, &mut warnings)?;
        let mut summary = self.finish(root, out, results, warnings)?;
        summary.previous = staging.publish().map_err(DataError::from)?;
        Ok(summary)
    }

    fn write_one(
        &self,
        root: &Path,
        item: &Item,
        out_stem: &str,
        split: Split,
    ) -> Result<Written, FormatError> {
        // Every accepted file is decoded in full, also one that is copied unchanged: a
        // truncated or mislabelled file never passes unnoticed.
        let file = read_image(&item.image)?;
        let (iw, ih) = (file.image.width(), file.image.height());
        let mut c = convert(&item.annotation, iw as usize, ih as usize, &self.rules)?;
        c.notes.extend(file.mismatch(&item.image));
        if (c.w, c.h) != (iw as usize, ih as usize) {
            return Err(DataError::SizeMismatch {
                image: item.image.clone(),
                mask: item.annotation.path().to_path_buf(),
                image_w: iw,
                image_h: ih,
                mask_w: c.w as u32,
                mask_h: c.h as u32,
            }
            .into());
        }
        // PNG and JPEG content is copied byte for byte, named by its content's format.
        let copy_as_is = self.opts.size.is_none()
            && matches!(file.format, image::ImageFormat::Png | image::ImageFormat::Jpeg);
        let (image_bytes, image_ext) = if copy_as_is {
            let ext = file.extension(&item.image);
            (file.bytes, ext)
        } else {
            let rgb = file.image.to_rgb8();
            let (w, h) = self.opts.size.map_or((c.w, c.h), |(h, w)| (w, h));
            let data = resize_rgb(rgb.as_raw(), c.w, c.h, w, h);
            (
                png(&item.image, image::ColorType::Rgb8, &data, w, h)?,
                "png".to_string(),
            )
        };
        if let Some((h, w)) = self.opts.size {
            c.labels = resize_mask(&c.labels, c.w, c.h, w, h);
            (c.w, c.h) = (w, h);
        }
        let ignore_raw = self.opts.ignore_value.unwrap_or(0);
        let raw: Vec<u8> = c
            .labels
            .iter()
            .map(|&l| match l {
                1 => 255,
                IGNORE => ignore_raw,
                _ => 0,
            })
            .collect();
        let mask_bytes = png(item.annotation.path(), image::ColorType::L8, &raw, c.w, c.h)?;
        let image = format!("{}/{IMG_DIR}/{out_stem}.{image_ext}", split.dir_name());
        let mask = format!("{}/{MASK_DIR}/{out_stem}.png", split.dir_name());
        for (rel, bytes) in [(&image, &image_bytes), (&mask, &mask_bytes)] {
            let p = root.join(rel);
            std::fs::write(&p, bytes).map_err(|e| FormatError::io(&p, e))?;
        }
        let entry = ManifestEntry {
            split,
            sequence: item.sequence.clone(),
            image_sha256: sha256_hex(&image_bytes),
            mask_sha256: sha256_hex(&mask_bytes),
            image,
            mask,
        };
        let count = |v: u8| c.labels.iter().filter(|&&l| l == v).count() as u64;
        Ok(Written {
            entry,
            frame: item.frame,
            traversable: count(1),
            ignored: count(IGNORE),
            total: c.labels.len() as u64,
            unknown: c.unknown,
            non_binary: c.non_binary,
            skipped_shapes: c.skipped_shapes,
            annotation: item.annotation.path().to_path_buf(),
            notes: c.notes,
        })
    }

    /// Unknown classes, non-binary masks, skipped shapes and unseen road colours.
    fn check_counts(
        &self,
        results: &[Written],
        warnings: &mut Vec<String>,
    ) -> Result<(), FormatError> {
        let with_unknown: Vec<&Written> =
            results.iter().filter(|w| !w.unknown.is_empty()).collect();
        if !with_unknown.is_empty() {
            let mut by_class: BTreeMap<&str, (u64, &Path)> = BTreeMap::new();
            for w in &with_unknown {
                for (k, n) in &w.unknown {
                    by_class.entry(k).or_insert((0, &w.annotation)).0 += n;
                }
            }
            let pixels = by_class.values().map(|v| v.0).sum();
            let examples: Vec<String> = by_class
                .iter()
                .take(EXAMPLES)
                .map(|(k, (n, f))| format!("{k} ({n} px, e.g. in {})", f.display()))
                .collect();
            if !self.opts.lenient {
                return Err(FormatError::UnknownClasses {
                    pixels,
                    files: with_unknown.len(),
                    examples,
                });
            }
            warnings.push(format!(
                "{pixels} pixels in {} file(s) of unlisted classes marked ignore: {}",
                with_unknown.len(),
                examples.join("; ")
            ));
        }
        let strict_or_warn = |msg: String, warnings: &mut Vec<String>| {
            if self.opts.strict {
                return Err(FormatError::Strict(msg));
            }
            warnings.push(msg);
            Ok(())
        };
        let non_binary: Vec<&Written> = results.iter().filter(|w| w.non_binary > 0).collect();
        if !non_binary.is_empty() {
            let px: u64 = non_binary.iter().map(|w| w.non_binary).sum();
            let files: Vec<&PathBuf> = non_binary.iter().map(|w| &w.annotation).collect();
            let msg = format!(
                "{} mask(s) had {px} pixels neither 0 nor 255, thresholded at 128, e.g. {}",
                non_binary.len(),
                examples(&files).join(", ")
            );
            strict_or_warn(msg, warnings)?;
        }
        let notes: Vec<&String> = results.iter().flat_map(|w| &w.notes).collect();
        if !notes.is_empty() {
            let shown: Vec<&str> = notes.iter().take(EXAMPLES).map(|n| n.as_str()).collect();
            strict_or_warn(
                format!("{} file(s) decoded by content, not by their extension: {}", notes.len(), shown.join("; ")),
                warnings,
            )?;
        }
        let shapes: usize = results.iter().map(|w| w.skipped_shapes).sum();
        if shapes > 0 {
            strict_or_warn(
                format!("skipped {shapes} LabelMe shape(s) without area or of unsupported type"),
                warnings,
            )?;
        }
        if !self.rules.road.is_empty() && results.iter().all(|w| w.traversable == 0) {
            return Err(road_never_seen(&self.rules.road, results));
        }
        Ok(())
    }

    fn finish(
        &self,
        root: &Path,
        out: &Path,
        mut results: Vec<Written>,
        mut warnings: Vec<String>,
    ) -> Result<PrepareSummary, FormatError> {
        results.sort_by(|a, b| {
            (
                a.entry.split,
                &a.entry.sequence,
                a.frame.is_none(),
                a.frame,
                &a.entry.image,
            )
                .cmp(&(
                    b.entry.split,
                    &b.entry.sequence,
                    b.frame.is_none(),
                    b.frame,
                    &b.entry.image,
                ))
        });
        let mut frames = [0usize; 3];
        let mut seqs: [BTreeSet<&str>; 3] = Default::default();
        for w in &results {
            frames[w.entry.split as usize] += 1;
            seqs[w.entry.split as usize].insert(&w.entry.sequence);
        }
        let assigned = self.items.iter().any(|i| i.split.is_none()).then_some(self.opts.ratios);
        warnings.extend(empty_splits(&frames, seqs.iter().map(|s| s.len()).sum(), assigned));
        let (trav, ign, total) = results.iter().fold((0, 0, 0), |a, w| {
            (a.0 + w.traversable, a.1 + w.ignored, a.2 + w.total)
        });
        let summary = PrepareSummary {
            out: out.to_path_buf(),
            frames,
            sequences: seqs.map(|s| s.len()),
            traversable_fraction: if total > ign {
                trav as f64 / (total - ign) as f64
            } else {
                0.0
            },
            ignored_pixels: ign,
            warnings,
            previous: None,
        };
        let manifest = SplitManifest {
            version: MANIFEST_VERSION,
            ratios: self.opts.ratios,
            generator: self.command_line(),
            files: results.into_iter().map(|w| w.entry).collect(),
        };
        manifest.write(&root.join(MANIFEST_FILE))?;
        self.write_side_file(root, &summary)?;
        Ok(summary)
    }

    /// The command that reproduces this run (recorded as the manifest's generator).
    fn command_line(&self) -> String {
        let o = &self.opts;
        let mut s = format!(
            "nanou prepare --format {} --src {}",
            o.format,
            self.src.display()
        );
        match (&o.map, o.format.has_classes() && o.road_colours.is_empty()) {
            (Some(MapChoice::Preset(p)), _) => s += &format!(" --map {p}"),
            (Some(MapChoice::File(f)), _) => s += &format!(" --map {}", f.display()),
            (None, true) => s += " --map path-only",
            (None, false) => {}
        }
        for [r, g, b] in &o.road_colours {
            s += &format!(" --road-color {r},{g},{b}");
        }
        if let Some((h, w)) = o.size {
            s += &format!(" --size {h}x{w}");
        }
        if let Some(v) = o.ignore_value {
            s += &format!(" --ignore-value {v}");
        }
        if o.lenient {
            s += " --lenient";
        }
        if o.strict {
            s += " --strict";
        }
        s
    }

    fn write_side_file(&self, root: &Path, summary: &PrepareSummary) -> Result<(), FormatError> {
        let o = &self.opts;
        let side = serde_json::json!({
            "format": o.format.name(),
            "source": self.src.display().to_string(),
            "command": self.command_line(),
            "class_map": self.rules.map.as_ref().map(|m| m.source_name.clone()),
            "traversable_classes": self.rules.map.as_ref().map(|m| m.traversable()),
            "road_colours": o.road_colours,
            "mask_values": { "not_traversable": 0, "traversable": 255, "ignore": o.ignore_value.unwrap_or(0) },
            "size_hw": o.size.map(|(h, w)| [h, w]),
            "frames": summary.frames,
            "sequences": summary.sequences,
            "traversable_fraction": summary.traversable_fraction,
            "ignored_pixels": summary.ignored_pixels,
            "warnings": summary.warnings,
        });
        let p = root.join(PREPARE_FILE);
        let text = serde_json::to_string_pretty(&side).expect("side file serializes");
        std::fs::write(&p, text + "\n").map_err(|e| FormatError::io(&p, e))
    }
}

/// One converted pair.
struct Written {
    entry: ManifestEntry,
    frame: Option<u64>,
    traversable: u64,
    ignored: u64,
    total: u64,
    unknown: BTreeMap<String, u64>,
    non_binary: u64,
    skipped_shapes: usize,
    annotation: PathBuf,
    /// Files decoded by content where their extension names another format.
    notes: Vec<String>,
}

fn png(
    context: &Path,
    colour: image::ColorType,
    data: &[u8],
    w: usize,
    h: usize,
) -> Result<Vec<u8>, FormatError> {
    let mut bytes = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut bytes);
    image::ImageEncoder::write_image(enc, data, w as u32, h as u32, colour.into()).map_err(
        |source| DataError::Encode {
            path: context.to_path_buf(),
            source,
        },
    )?;
    Ok(bytes)
}

/// Output stems: the image stem, prefixed with the sequence where two items share a stem.
fn output_stems(items: &[Item]) -> Result<Vec<String>, FormatError> {
    let mut count: BTreeMap<&str, usize> = BTreeMap::new();
    for i in items {
        *count.entry(&i.stem).or_default() += 1;
    }
    let names: Vec<String> = items
        .iter()
        .map(|i| {
            if count[i.stem.as_str()] > 1 {
                let seq: String = i
                    .sequence
                    .chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || c == '-' {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect();
                format!("{seq}_{}", i.stem)
            } else {
                i.stem.clone()
            }
        })
        .collect();
    let mut seen: BTreeMap<&str, &Path> = BTreeMap::new();
    for (n, i) in names.iter().zip(items) {
        if let Some(prev) = seen.insert(n, &i.image) {
            return Err(FormatError::NameClash {
                name: n.clone(),
                first: prev.to_path_buf(),
                second: i.image.clone(),
            });
        }
    }
    Ok(names)
}

/// The error for road colours that no mask contains, with the most frequent colours of a few
/// masks (the true colour is usually off by one in a channel).
fn road_never_seen(road: &[[u8; 3]], results: &[Written]) -> FormatError {
    let mut hist: BTreeMap<[u8; 3], u64> = BTreeMap::new();
    for w in results.iter().take(20) {
        if let Ok(img) = decode(&w.annotation, &mut Vec::new()) {
            for p in img.to_rgb8().pixels() {
                *hist.entry(p.0).or_default() += 1;
            }
        }
    }
    let mut top: Vec<([u8; 3], u64)> = hist.into_iter().collect();
    top.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let fmt = |c: &[u8; 3]| format!("({},{},{})", c[0], c[1], c[2]);
    FormatError::ColourNeverSeen {
        wanted: road.iter().map(fmt).collect::<Vec<_>>().join(" "),
        frequent: top
            .iter()
            .take(EXAMPLES)
            .map(|(c, n)| format!("{} ×{n}", fmt(c)))
            .collect(),
    }
}
