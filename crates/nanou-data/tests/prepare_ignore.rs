//! The loader honours the ignore value `nanou prepare --ignore-value` declares in prepare.json.

use std::path::Path;

use image::{Rgb, RgbImage};
use nanou_data::formats::{Format, PrepareOptions, prepare};
use nanou_data::{Dataset, IGNORE, LoadOptions, Split};

/// RUGD colours (official class table): dirt (traversable), grass (not), void (ignore).
const DIRT: [u8; 3] = [108, 64, 20];
const GRASS: [u8; 3] = [0, 102, 0];
const VOID: [u8; 3] = [0, 0, 0];

fn write_rugd(src: &Path) {
    for scene in ["creek", "park-1", "trail-7"] {
        let (fdir, adir) = (src.join("RUGD_frames-with-annotations").join(scene), src.join("RUGD_annotations").join(scene));
        std::fs::create_dir_all(&fdir).unwrap();
        std::fs::create_dir_all(&adir).unwrap();
        for f in [1u32, 2] {
            let name = format!("{scene}_{f:05}.png");
            RgbImage::from_fn(8, 6, |x, y| Rgb([(x * 20) as u8, (y * 30) as u8, f as u8])).save(fdir.join(&name)).unwrap();
            // Left quarter void, then dirt, right half grass.
            RgbImage::from_fn(8, 6, |x, _| Rgb(if x < 2 { VOID } else if x < 4 { DIRT } else { GRASS })).save(adir.join(&name)).unwrap();
        }
    }
}

#[test]
fn declared_ignore_value_becomes_label_255_on_load() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("RUGD");
    write_rugd(&src);
    let out = t.path().join("out");
    let mut opts = PrepareOptions::new(Format::Rugd);
    opts.ignore_value = Some(7);
    prepare(&src, &out, &opts, &|| {}).unwrap();
    let load = |o: &LoadOptions| {
        Split::ALL.into_iter().filter(|s| out.join(s.dir_name()).is_dir()).flat_map(|s| Dataset::open(&out, s, o).unwrap().samples().to_vec()).collect::<Vec<_>>()
    };
    let quiet = LoadOptions { warn: false, ..LoadOptions::default() };
    // Default options: the void quarter (x < 2 of 8 → columns 0..20 of 80) is ignore, nothing else.
    for s in load(&quiet) {
        for (i, &m) in s.mask.iter().enumerate() {
            let x = i % nanou_data::INPUT_W;
            let want = if x < 20 { IGNORE } else if x < 40 { 1 } else { 0 };
            assert_eq!(m, want, "{} pixel {i}", s.name);
        }
    }
    // Without the declaration, the raw 7s are thresholded into "not traversable".
    std::fs::remove_file(out.join("prepare.json")).unwrap();
    assert!(load(&quiet).iter().all(|s| !s.mask.contains(&IGNORE)));
}
