//! `prepare` on small fixtures in each dataset's official layout and naming; masks checked
//! pixel for pixel against hand-computed expectations, splits checked for sequence leakage.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use image::{GrayImage, Luma, Rgb, RgbImage};
use nanou_data::formats::{Format, MapChoice, PrepareOptions, prepare};
use nanou_data::{Dataset, LoadOptions, Split, SplitManifest};

fn mkdir(p: &Path) {
    std::fs::create_dir_all(p).unwrap();
}

fn photo(w: u32, h: u32, seed: u8) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        Rgb([(x * 20) as u8 ^ seed, (y * 30) as u8, seed.wrapping_mul(7)])
    })
}

fn read_grey(p: &Path) -> GrayImage {
    image::open(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_luma8()
}

/// The prepared mask of `stem` (searched in every split) as rows of raw values.
fn mask_of(out: &Path, stem: &str) -> Vec<Vec<u8>> {
    let m = Split::ALL
        .iter()
        .map(|s| {
            out.join(s.dir_name())
                .join("mask")
                .join(format!("{stem}.png"))
        })
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("no mask {stem}.png in {}", out.display()));
    let g = read_grey(&m);
    (0..g.height())
        .map(|y| (0..g.width()).map(|x| g.get_pixel(x, y).0[0]).collect())
        .collect()
}

fn expect(w: usize, h: usize, f: impl Fn(usize, usize) -> u8) -> Vec<Vec<u8>> {
    (0..h).map(|y| (0..w).map(|x| f(x, y)).collect()).collect()
}

/// Every sequence sits in exactly one split, files are where the manifest says, and the
/// result loads with the crate's loader (checksums verified).
fn check_split_integrity(out: &Path) -> SplitManifest {
    let m = SplitManifest::read(&out.join("split.json")).unwrap();
    let mut by_seq: BTreeMap<&str, BTreeSet<Split>> = BTreeMap::new();
    for e in &m.files {
        by_seq.entry(&e.sequence).or_default().insert(e.split);
        assert!(e.image.starts_with(&format!("{}/img/", e.split)), "{e:?}");
        assert!(
            out.join(&e.image).is_file() && out.join(&e.mask).is_file(),
            "{e:?}"
        );
    }
    for (s, splits) in &by_seq {
        assert_eq!(splits.len(), 1, "sequence {s} crosses splits {splits:?}");
    }
    let mut loaded = 0;
    for sp in Split::ALL {
        if m.files.iter().any(|e| e.split == sp) {
            loaded += Dataset::open(
                out,
                sp,
                &LoadOptions {
                    warn: false,
                    ..LoadOptions::default()
                },
            )
            .unwrap()
            .len();
        }
    }
    assert_eq!(loaded, m.files.len());
    m
}

fn no_leftovers(parent: &Path) {
    let hidden: Vec<PathBuf> = std::fs::read_dir(parent)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "staging folders left: {hidden:?}");
}

// ---------------------------------------------------------------- BotanicGarden, LabelMe

const BG_W: usize = 8;
const BG_H: usize = 6;

fn bg_name(seq: u32, frame: u32) -> String {
    format!("img_c54d7a_22290063136_seq_{seq:06}_{frame:06}")
}

/// A road polygon over x∈[0,4), then a tree drawn later over x∈[2,6)×y∈[2,4), a sky
/// rectangle over x∈[6,8)×y∈[0,1), and a grass line (no area: skipped and counted).
fn labelme_json(label_road: &str) -> String {
    format!(
        r#"{{"version": "5.2.1", "flags": {{}}, "imagePath": "x.tif", "imageData": null,
        "imageHeight": {BG_H}, "imageWidth": {BG_W}, "shapes": [
          {{"label": "{label_road}", "points": [[0,0],[4,0],[4,6],[0,6]], "group_id": null, "shape_type": "polygon", "flags": {{}}}},
          {{"label": "tree", "points": [[2,2],[6,2],[6,4],[2,4]], "shape_type": "polygon"}},
          {{"label": "sky", "points": [[6,0],[8,1]], "shape_type": "rectangle"}},
          {{"label": "grass", "points": [[7,5],[7.5,5.5]], "shape_type": "line"}}
        ]}}"#
    )
}

fn bg_expected(x: usize, y: usize) -> u8 {
    let road = x < 4;
    let tree = (2..6).contains(&x) && (2..4).contains(&y);
    if road && !tree { 255 } else { 0 }
}

fn write_bg(src: &Path) {
    // Three sequences; frames 9, 10 and 100 sort numerically, not as text.
    for seq in 0..3 {
        let dir = src.join(format!("1005-0{seq}"));
        mkdir(&dir);
        for frame in [100, 9, 10] {
            let name = bg_name(seq, frame);
            photo(BG_W as u32, BG_H as u32, (seq * 10 + frame) as u8)
                .save(dir.join(format!("{name}.tif")))
                .unwrap();
            std::fs::write(dir.join(format!("{name}.json")), labelme_json("road")).unwrap();
        }
    }
}

#[test]
fn botanic_garden_labelme_polygons_rasterize_by_class_name_later_shapes_on_top() {
    let t = tempfile::tempdir().unwrap();
    let (src, out) = (t.path().join("bg"), t.path().join("out"));
    write_bg(&src);
    let s = prepare(
        &src,
        &out,
        &PrepareOptions::new(Format::BotanicGarden),
        &|| {},
    )
    .unwrap();
    assert_eq!(s.frames.iter().sum::<usize>(), 9);
    assert_eq!(s.sequences, [1, 1, 1]);
    // One skipped `line` shape per file, counted.
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("skipped 9 LabelMe shape")),
        "{:?}",
        s.warnings
    );
    for seq in 0..3 {
        for frame in [9, 10, 100] {
            let name = bg_name(seq, frame);
            assert_eq!(
                mask_of(&out, &name),
                expect(BG_W, BG_H, bg_expected),
                "{name}"
            );
        }
    }
    let m = check_split_integrity(&out);
    // TIFF frames become PNG with the same pixels; frame order is numeric within a sequence.
    let e = &m.files[0];
    assert!(e.image.ends_with(".png"), "{e:?}");
    let stem = e.image.rsplit('/').next().unwrap().trim_end_matches(".png");
    let (seq, frame): (u32, u32) = (stem[27..33].parse().unwrap(), stem[34..].parse().unwrap());
    assert_eq!(
        image::open(out.join(&e.image)).unwrap().to_rgb8(),
        photo(BG_W as u32, BG_H as u32, (seq * 10 + frame) as u8)
    );
    let frames: Vec<&str> = m
        .files
        .iter()
        .filter(|f| f.sequence == m.files[0].sequence)
        .map(|f| &f.image[f.image.len() - 10..])
        .collect();
    assert_eq!(frames, vec!["000009.png", "000010.png", "000100.png"]);
    assert!(
        m.generator.contains("--format botanic-garden") && m.generator.contains("--map path-only")
    );
    no_leftovers(t.path());
}

#[test]
fn botanic_garden_drivable_preset_and_resize() {
    let t = tempfile::tempdir().unwrap();
    let (src, out) = (t.path().join("bg"), t.path().join("out"));
    write_bg(&src);
    // "grass" is drivable but the only grass shape is a line (skipped); rename road → bridge:
    // bridge is traversable under drivable, not under path-only.
    for e in walk_json(&src) {
        std::fs::write(&e, labelme_json("bridge")).unwrap();
    }
    let mut opts = PrepareOptions::new(Format::BotanicGarden);
    opts.map = Some(MapChoice::Preset("drivable".into()));
    opts.size = Some((3, 4));
    prepare(&src, &out, &opts, &|| {}).unwrap();
    // 2× majority vote of the 8×6 expectation: each output pixel covers a 2×2 block; ties
    // go to the lower label (0). Blocks: x 0-1 all road → 255; x 2-3 road except rows 2-3
    // (tree) → rows 0 and 2 are 255, row 1 (y 2..4) 0; x ≥ 4 → 0.
    assert_eq!(
        mask_of(&out, &bg_name(0, 9)),
        vec![
            vec![255, 255, 0, 0],
            vec![255, 0, 0, 0],
            vec![255, 255, 0, 0]
        ]
    );
    let img = image::open(
        out.join(&SplitManifest::read(&out.join("split.json")).unwrap().files[0].image),
    )
    .unwrap();
    assert_eq!((img.width(), img.height()), (4, 3));
}

fn walk_json(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            v.extend(walk_json(&p));
        } else if p.extension().is_some_and(|e| e == "json") {
            v.push(p);
        }
    }
    v
}

// ---------------------------------------------------------------- BotanicGarden, colour masks

#[test]
fn botanic_garden_colour_masks_match_the_road_colour_exactly() {
    let t = tempfile::tempdir().unwrap();
    let (src, out) = (t.path().join("bgc"), t.path().join("out"));
    mkdir(&src.join("img"));
    mkdir(&src.join("mask"));
    // (248,249,172) is road; (248,249,173) — one off in blue — is not.
    let colour = |x: u32, y: u32| match (x + y) % 3 {
        0 => Rgb([248, 249, 172]),
        1 => Rgb([248, 249, 173]),
        _ => Rgb([0, 128, 0]),
    };
    for seq in 0..3 {
        let name = bg_name(seq, 1);
        photo(5, 4, seq as u8)
            .save(src.join("img").join(format!("{name}.png")))
            .unwrap();
        RgbImage::from_fn(5, 4, colour)
            .save(src.join("mask").join(format!("{name}.png")))
            .unwrap();
    }
    let mut opts = PrepareOptions::new(Format::BotanicGarden);
    opts.road_colours = vec![[248, 249, 172]];
    prepare(&src, &out, &opts, &|| {}).unwrap();
    let want = expect(5, 4, |x, y| if (x + y) % 3 == 0 { 255 } else { 0 });
    assert_eq!(mask_of(&out, &bg_name(1, 1)), want);
    check_split_integrity(&out);
    // PNG frames are copied byte for byte.
    let m = SplitManifest::read(&out.join("split.json")).unwrap();
    let e = m
        .files
        .iter()
        .find(|e| e.image.ends_with(&format!("{}.png", bg_name(2, 1))))
        .unwrap();
    assert_eq!(
        std::fs::read(out.join(&e.image)).unwrap(),
        std::fs::read(src.join("img").join(format!("{}.png", bg_name(2, 1)))).unwrap()
    );

    // A road colour absent from every mask is an error listing the colours that are there.
    let mut wrong = opts.clone();
    wrong.road_colours = vec![[248, 249, 171]];
    let err = prepare(&src, &t.path().join("out2"), &wrong, &|| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("(248,249,171)") && err.contains("(248,249,172) ×"),
        "{err}"
    );
    assert!(!t.path().join("out2").exists());
}

// ---------------------------------------------------------------- TinyAgri

#[test]
fn tinyagri_frames_pair_with_mask_n_in_the_mirrored_tree() {
    let t = tempfile::tempdir().unwrap();
    let (src, out) = (t.path().join("TinyAgri"), t.path().join("out"));
    let scenes = [
        ("Tomatoes/scene1", "d6_s1"),
        ("Tomatoes/scene2", "d6_s2"),
        ("Crops/scene1", "d7_s1"),
        ("Crops/scene2", "d7_s2"),
    ];
    for (k, (scene, prefix)) in scenes.iter().enumerate() {
        let (idir, mdir) = (src.join(scene), src.join("masks").join(scene));
        mkdir(&idir);
        mkdir(&mdir);
        for n in [1u32, 2, 10] {
            photo(6, 4, n as u8)
                .save(idir.join(format!("{prefix}_frame{n}.png")))
                .unwrap();
            // Mask n of scene k: column x is path iff x < n % 5 + k.
            GrayImage::from_fn(6, 4, |x, _| {
                Luma([if x < n % 5 + k as u32 { 255 } else { 0 }])
            })
            .save(mdir.join(format!("mask{n}.png")))
            .unwrap();
        }
    }
    let s = prepare(&src, &out, &PrepareOptions::new(Format::TinyAgri), &|| {}).unwrap();
    assert_eq!(s.frames.iter().sum::<usize>(), 12);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    for (k, (_, prefix)) in scenes.iter().enumerate() {
        for n in [1usize, 2, 10] {
            assert_eq!(
                mask_of(&out, &format!("{prefix}_frame{n}")),
                expect(6, 4, |x, _| if x < n % 5 + k { 255 } else { 0 })
            );
        }
    }
    let m = check_split_integrity(&out);
    let seqs: BTreeSet<&str> = m.files.iter().map(|e| e.sequence.as_str()).collect();
    assert_eq!(
        seqs,
        ["d6_s1", "d6_s2", "d7_s1", "d7_s2"].into_iter().collect()
    );
}

// ---------------------------------------------------------------- RUGD

const DIRT: [u8; 3] = [108, 64, 20];
const GRASS: [u8; 3] = [0, 102, 0];
const VOID: [u8; 3] = [0, 0, 0];
const CONCRETE: [u8; 3] = [101, 101, 11];

fn rugd_colour(x: u32, y: u32) -> [u8; 3] {
    [DIRT, GRASS, VOID, CONCRETE][((x + 2 * y) % 4) as usize]
}

fn write_rugd(src: &Path) {
    for scene in ["creek", "park-1", "trail-7"] {
        let (fdir, adir) = (
            src.join("RUGD_frames-with-annotations").join(scene),
            src.join("RUGD_annotations").join(scene),
        );
        mkdir(&fdir);
        mkdir(&adir);
        for f in [1, 2] {
            let name = format!("{scene}_{f:05}.png");
            photo(4, 3, f as u8).save(fdir.join(&name)).unwrap();
            RgbImage::from_fn(4, 3, |x, y| Rgb(rugd_colour(x, y)))
                .save(adir.join(&name))
                .unwrap();
        }
    }
}

#[test]
fn rugd_colour_masks_through_path_only_and_drivable() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("RUGD");
    write_rugd(&src);
    let cls = |x: usize, y: usize| rugd_colour(x as u32, y as u32);

    let mut opts = PrepareOptions::new(Format::Rugd);
    opts.ignore_value = Some(7);
    let out = t.path().join("path-only");
    let s = prepare(&src, &out, &opts, &|| {}).unwrap();
    // path-only: dirt, concrete → 255; grass → 0; void → ignore (7).
    let want = expect(4, 3, |x, y| match cls(x, y) {
        DIRT | CONCRETE => 255,
        VOID => 7,
        _ => 0,
    });
    assert_eq!(mask_of(&out, "park-1_00002"), want);
    assert_eq!(s.ignored_pixels, 6 * 3, "three void pixels per 4×3 frame");
    let m = check_split_integrity(&out);
    assert_eq!(
        m.files
            .iter()
            .map(|e| e.sequence.as_str())
            .collect::<BTreeSet<_>>()
            .len(),
        3
    );
    // Loading with the ignore value gives label 255 (ignore) there.
    let sp = m.files[0].split;
    let ds = Dataset::open(
        &out,
        sp,
        &LoadOptions {
            ignore_value: Some(7),
            warn: false,
            ..LoadOptions::default()
        },
    )
    .unwrap();
    assert!(ds.get(0).mask.contains(&nanou_data::IGNORE));

    let mut opts = PrepareOptions::new(Format::Rugd);
    opts.map = Some(MapChoice::Preset("drivable".into()));
    let out = t.path().join("drivable");
    prepare(&src, &out, &opts, &|| {}).unwrap();
    // drivable: grass joins; void is ignore, written as 0 without an ignore value.
    assert_eq!(
        mask_of(&out, "creek_00001"),
        expect(4, 3, |x, y| if cls(x, y) == VOID { 0 } else { 255 })
    );
}

#[test]
fn class_map_files_in_toml_and_json() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("RUGD");
    write_rugd(&src);
    let map = t.path().join("grass.json");
    std::fs::write(&map, r#"{"dataset": "rugd", "traversable": ["grass"], "ignore": [], "unlisted": "not_traversable"}"#).unwrap();
    let mut opts = PrepareOptions::new(Format::Rugd);
    opts.map = Some(MapChoice::File(map));
    let out = t.path().join("out");
    prepare(&src, &out, &opts, &|| {}).unwrap();
    assert_eq!(
        mask_of(&out, "trail-7_00001"),
        expect(4, 3, |x, y| if rugd_colour(x as u32, y as u32) == GRASS {
            255
        } else {
            0
        })
    );
}

// ---------------------------------------------------------------- RELLIS-3D

fn rellis_id(x: u32, y: u32) -> u8 {
    [1, 3, 0, 33, 10][((x * 3 + y) % 5) as usize]
}

#[test]
fn rellis_id_masks_and_frame_names_shared_across_sequences() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("download");
    for seq in ["00000", "00001", "00002", "00003"] {
        let base = src.join("Rellis-3D").join(seq);
        let (idir, ldir) = (
            base.join("pylon_camera_node"),
            base.join("pylon_camera_node_label_id"),
        );
        mkdir(&idir);
        mkdir(&ldir);
        for (f, ts) in [(0, "1581624652_750"), (104, "1581624663_049")] {
            let stem = format!("frame{f:06}-{ts}");
            photo(5, 4, f as u8)
                .save(idir.join(format!("{stem}.jpg")))
                .unwrap();
            GrayImage::from_fn(5, 4, |x, y| Luma([rellis_id(x, y)]))
                .save(ldir.join(format!("{stem}.png")))
                .unwrap();
        }
    }
    let mut opts = PrepareOptions::new(Format::Rellis);
    opts.ignore_value = Some(100);
    let out = t.path().join("out");
    prepare(&src, &out, &opts, &|| {}).unwrap();
    // path-only: dirt (1), asphalt (10) → 255; grass (3), mud (33) → 0; void (0) → 100.
    let want = expect(5, 4, |x, y| match rellis_id(x as u32, y as u32) {
        1 | 10 => 255,
        0 => 100,
        _ => 0,
    });
    // Stems repeat across sequences, so outputs carry the sequence as a prefix.
    assert_eq!(mask_of(&out, "00002_frame000104-1581624663_049"), want);
    let m = check_split_integrity(&out);
    assert_eq!(m.files.len(), 8);
    // JPEGs are copied unchanged (no second lossy encode).
    let e = m
        .files
        .iter()
        .find(|e| e.image.ends_with("00001_frame000000-1581624652_750.jpg"))
        .unwrap();
    let orig = src.join("Rellis-3D/00001/pylon_camera_node/frame000000-1581624652_750.jpg");
    assert_eq!(
        std::fs::read(out.join(&e.image)).unwrap(),
        std::fs::read(orig).unwrap()
    );
}

// ---------------------------------------------------------------- folder

#[test]
fn folder_of_binary_masks_with_subfolder_sequences() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("mine");
    for seq in ["walk", "run", "jog"] {
        mkdir(&src.join("img").join(seq));
        mkdir(&src.join("mask").join(seq));
        for f in 0..2u32 {
            let name = format!("{seq}{f}");
            photo(3, 2, f as u8)
                .save(src.join("img").join(seq).join(format!("{name}.png")))
                .unwrap();
            GrayImage::from_fn(3, 2, |x, y| {
                Luma([if (x + y + f) % 2 == 0 { 255 } else { 0 }])
            })
            .save(src.join("mask").join(seq).join(format!("{name}.png")))
            .unwrap();
        }
    }
    let out = t.path().join("out");
    let s = prepare(&src, &out, &PrepareOptions::new(Format::Folder), &|| {}).unwrap();
    // Three sequences: one for each split, so none is empty and nothing is warned of.
    assert_eq!(s.sequences, [1, 1, 1]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(
        mask_of(&out, "run1"),
        expect(3, 2, |x, y| if (x + y + 1) % 2 == 0 { 255 } else { 0 })
    );
    let m = check_split_integrity(&out);
    assert_eq!(
        m.files
            .iter()
            .map(|e| e.sequence.as_str())
            .collect::<BTreeSet<_>>(),
        ["jog", "run", "walk"].into_iter().collect()
    );
}

/// A source of one sequence fills only train, as sequences are never divided: `prepare` says
/// so, since `train` would refuse the empty val split and `eval` the empty test split.
#[test]
fn one_sequence_leaves_val_and_test_empty_and_says_so() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("mine");
    mkdir(&src.join("img"));
    mkdir(&src.join("mask"));
    photo(3, 2, 1).save(src.join("img/a.png")).unwrap();
    GrayImage::from_fn(3, 2, |x, _| Luma([if x == 0 { 255 } else { 0 }])).save(src.join("mask/a.png")).unwrap();
    let s = prepare(&src, &t.path().join("out"), &PrepareOptions::new(Format::Folder), &|| {}).unwrap();
    assert_eq!((s.frames, s.sequences), ([1, 0, 0], [1, 0, 0]));
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    let w = &s.warnings[0];
    assert!(w.starts_with("val and test empty: the source's 1 sequence(s) cannot fill every split") && w.ends_with("`nanou eval` test)"), "{w}");
}

/// The most common layout users have, `{train,val,test}/{img,mask}`, keeps the split it came
/// with instead of being re-split by sequence.
#[test]
fn folder_already_split_keeps_its_split() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("mine");
    let given = [("train", "walk"), ("val", "run"), ("test", "jog")];
    for (split, seq) in given {
        for f in 0..2u32 {
            let name = format!("{seq}_{f}");
            let (img, mask) = (src.join(split).join("img"), src.join(split).join("mask"));
            mkdir(&img);
            mkdir(&mask);
            photo(3, 2, f as u8).save(img.join(format!("{name}.png"))).unwrap();
            GrayImage::from_fn(3, 2, |x, _| Luma([if x == 0 { 255 } else { 0 }]))
                .save(mask.join(format!("{name}.png")))
                .unwrap();
        }
    }
    let out = t.path().join("out");
    let s = prepare(&src, &out, &PrepareOptions::new(Format::Folder), &|| {}).unwrap();
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let m = check_split_integrity(&out);
    assert_eq!(m.files.len(), 6);
    for (split, seq) in given {
        for e in m.files.iter().filter(|e| e.sequence == seq) {
            assert_eq!(e.split.dir_name(), split, "{}", e.image);
            assert!(e.image.starts_with(&format!("{split}/img/")), "{}", e.image);
        }
    }
    assert_eq!(mask_of(&out, "jog_1"), expect(3, 2, |x, _| if x == 0 { 255 } else { 0 }));
}
