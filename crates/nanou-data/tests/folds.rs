//! Fold datasets on disk: each loads as a normal dataset whose splits hold exactly the fold's
//! sequences, and the source's test split is never needed.

use std::collections::BTreeSet;

use nanou_data::fold_datasets::{fold_dir, list_frames, sequence_sizes, write_folds};
use nanou_data::folds::grouped_k_fold;
use nanou_data::synth::{SynthConfig, generate};
use nanou_data::{Dataset, LoadOptions, Split};

#[test]
fn fold_datasets_load_with_the_folds_sequences_without_the_source_test_split() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("src");
    generate(&src, &SynthConfig { sequences: 6, frames: 2, jpeg: false, ..Default::default() }, &|| {}).unwrap();
    // Only train and val may be read: remove the test split altogether.
    std::fs::remove_dir_all(src.join("test")).unwrap();
    let frames = list_frames(&src, &[Split::Train, Split::Val]).unwrap();
    let sizes = sequence_sizes(&frames);
    let folds = grouped_k_fold(&sizes, 2, 0.2).unwrap();
    let dst = t.path().join("folds");
    write_folds(&dst, &src, &folds, &frames, "test").unwrap();
    assert!(!dst.with_extension("part").exists());
    let opts = LoadOptions { warn: false, ..LoadOptions::default() };
    let mut scored_frames = 0;
    for f in &folds {
        let root = fold_dir(&dst, f.index);
        for (split, want) in [(Split::Train, &f.train), (Split::Val, &f.early_stop), (Split::Test, &f.scored)] {
            let ds = Dataset::open(&root, split, &opts).unwrap_or_else(|e| panic!("fold {} {split}: {e}", f.index));
            let got: BTreeSet<String> = ds.sequences().into_iter().collect();
            assert_eq!(got, want.iter().cloned().collect::<BTreeSet<_>>(), "fold {} {split}", f.index);
            let n: usize = want.iter().map(|s| sizes[s]).sum();
            assert_eq!(ds.len(), n);
            if split == Split::Test {
                scored_frames += n;
            }
        }
    }
    assert_eq!(scored_frames, frames.len(), "every frame is scored exactly once");
    // Writing again over existing folds is refused.
    assert!(write_folds(&dst, &src, &folds, &frames, "test").unwrap_err().to_string().contains("already exists"));
}
