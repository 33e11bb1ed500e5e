//! One annotation → binary labels (0, 1, [`IGNORE`]) at the annotation's resolution.

use std::collections::BTreeMap;
use std::path::Path;

use super::classmap::ClassMap;
use super::error::FormatError;
use super::labelme;
use super::source::Annotation;
use super::tables::{RELLIS_IDS, RUGD_COLOURS};
use crate::error::DataError;
use crate::mask::{IGNORE, binarize};

/// Per-run lookup tables built once from the class map.
#[derive(Debug)]
pub struct Rules {
    /// The class map (LabelMe names; RUGD / RELLIS class names).
    pub map: Option<ClassMap>,
    /// Road colours of BotanicGarden colour masks.
    pub road: Vec<[u8; 3]>,
    rugd: Vec<([u8; 3], Result<u8, String>)>,
    rellis: Vec<Result<u8, String>>,
}

impl Rules {
    /// Builds the colour and id lookups through `map`.
    pub fn new(map: Option<ClassMap>, road: Vec<[u8; 3]>) -> Self {
        let through = |name: &str| match map.as_ref().and_then(|m| m.lookup(name)) {
            Some(t) => Ok(t.label()),
            None => Err(name.to_string()),
        };
        let rugd = RUGD_COLOURS.iter().map(|(n, c)| (*c, through(n))).collect();
        let mut rellis: Vec<Result<u8, String>> =
            (0..=255u8).map(|id| Err(format!("id {id}"))).collect();
        for (id, n) in RELLIS_IDS {
            rellis[id as usize] = through(n);
        }
        Self {
            map,
            road,
            rugd,
            rellis,
        }
    }
}

/// Labels of one annotation and what was unusual about it.
#[derive(Debug, Default)]
pub struct Converted {
    /// `w·h` labels.
    pub labels: Vec<u8>,
    /// Width.
    pub w: usize,
    /// Height.
    pub h: usize,
    /// Pixels of classes the map does not know (labelled [`IGNORE`]), by class.
    pub unknown: BTreeMap<String, u64>,
    /// Grey pixels neither 0 nor 255 in binary masks (thresholded at 128).
    pub non_binary: u64,
    /// LabelMe shapes skipped (no area or unsupported type).
    pub skipped_shapes: usize,
    /// Annotation files decoded by content where their extension names another format.
    pub notes: Vec<String>,
}

/// The one image reader ([`crate::image_file`]); an extension that disagrees with the
/// content is noted in `notes`.
pub(crate) fn decode(path: &Path, notes: &mut Vec<String>) -> Result<image::DynamicImage, DataError> {
    let file = crate::image_file::read_image(path)?;
    notes.extend(file.mismatch(path));
    Ok(file.image)
}

fn counted(unknown: &mut BTreeMap<String, u64>, key: &str) {
    match unknown.get_mut(key) {
        Some(n) => *n += 1,
        None => {
            unknown.insert(key.to_string(), 1);
        }
    }
}

/// Converts `annotation` for an image of `image_w`×`image_h` pixels.
pub fn convert(
    annotation: &Annotation,
    image_w: usize,
    image_h: usize,
    rules: &Rules,
) -> Result<Converted, FormatError> {
    let mut out = Converted {
        w: image_w,
        h: image_h,
        ..Default::default()
    };
    match annotation {
        Annotation::LabelMe(path) => {
            let file = labelme::read(path)?;
            if let (Some(w), Some(h)) = (file.image_width, file.image_height)
                && (w as usize, h as usize) != (image_w, image_h)
            {
                return Err(FormatError::LabelMe {
                    path: path.clone(),
                    reason: format!(
                        "imageWidth×imageHeight is {w}x{h} but the image is {image_w}x{image_h}"
                    ),
                });
            }
            let map = rules.map.as_ref().expect("LabelMe rules carry a class map");
            let r = labelme::rasterize(&file, path, image_w, image_h, map)?;
            (out.labels, out.unknown, out.skipped_shapes) = (r.labels, r.unknown, r.skipped_shapes);
        }
        Annotation::RoadColour(path) => {
            let rgb = decode(path, &mut out.notes)?.to_rgb8();
            (out.w, out.h) = (rgb.width() as usize, rgb.height() as usize);
            out.labels = rgb
                .pixels()
                .map(|p| rules.road.contains(&p.0) as u8)
                .collect();
        }
        Annotation::RugdColour(path) => {
            let rgb = decode(path, &mut out.notes)?.to_rgb8();
            (out.w, out.h) = (rgb.width() as usize, rgb.height() as usize);
            let mut labels = Vec::with_capacity(out.w * out.h);
            for p in rgb.pixels() {
                match rules.rugd.iter().find(|(c, _)| *c == p.0) {
                    Some((_, Ok(l))) => labels.push(*l),
                    Some((_, Err(name))) => {
                        counted(&mut out.unknown, name);
                        labels.push(IGNORE);
                    }
                    None => {
                        let [r, g, b] = p.0;
                        counted(&mut out.unknown, &format!("colour ({r},{g},{b})"));
                        labels.push(IGNORE);
                    }
                }
            }
            out.labels = labels;
        }
        Annotation::RellisId(path) => {
            let ids = decode(path, &mut out.notes)?;
            if ids.color().channel_count() != 1 {
                return Err(FormatError::Layout {
                    path: path.clone(),
                    format: "rellis",
                    reason: format!("id masks are single-channel, this one is {:?}", ids.color()),
                });
            }
            let ids = ids.to_luma8();
            (out.w, out.h) = (ids.width() as usize, ids.height() as usize);
            let mut labels = Vec::with_capacity(out.w * out.h);
            for &id in ids.as_raw() {
                match &rules.rellis[id as usize] {
                    Ok(l) => labels.push(*l),
                    Err(name) => {
                        counted(&mut out.unknown, name);
                        labels.push(IGNORE);
                    }
                }
            }
            out.labels = labels;
        }
        Annotation::Binary(path) => {
            let grey = decode(path, &mut out.notes)?.to_luma8();
            (out.w, out.h) = (grey.width() as usize, grey.height() as usize);
            let b = binarize(grey.as_raw(), None);
            (out.labels, out.non_binary) = (b.labels, b.non_binary);
        }
    }
    Ok(out)
}
