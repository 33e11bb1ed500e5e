//! Splits: the `Split` enum and the deterministic, sequence-aware 70/20/10 assignment.
//!
//! Whole sequences go to one split, never individual frames: neighbouring frames are
//! near-duplicates, so a frame-level split leaks.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A dataset split; its folder name is `train`, `val` or `test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training data.
    Train,
    /// Validation data (early stopping, calibration).
    Val,
    /// Held-out test data.
    Test,
}

impl Split {
    /// All splits in canonical order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Val, Split::Test];

    /// The folder name of the split.
    pub fn dir_name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.dir_name())
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "train" => Ok(Split::Train),
            "val" => Ok(Split::Val),
            "test" => Ok(Split::Test),
            _ => Err(format!("unknown split {s:?} (expected train, val or test)")),
        }
    }
}

/// The project's default ratios: 70 % train, 20 % val, 10 % test (of frames).
pub const DEFAULT_RATIOS: [f64; 3] = [0.7, 0.2, 0.1];

/// FNV-1a of a string: a stable, platform-independent tie-break that does not follow name order.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// Assigns whole sequences to splits so that frame counts approach `ratios`.
///
/// Deterministic and independent of input order: sequences are taken largest first (ties by a
/// hash of the name, then the name), each to the split with the largest remaining deficit
/// `ratio·total − assigned`. The first three sequences seed train, val and test when there are
/// at least three sequences and those ratios are non-zero, so no split is left empty.
pub fn assign_sequences(sizes: &BTreeMap<String, usize>, ratios: [f64; 3]) -> BTreeMap<String, Split> {
    let mut order: Vec<(&String, usize)> = sizes.iter().map(|(k, &v)| (k, v)).collect();
    order.sort_by(|a, b| b.1.cmp(&a.1).then(fnv1a(a.0).cmp(&fnv1a(b.0))).then(a.0.cmp(b.0)));
    let total: usize = order.iter().map(|x| x.1).sum();
    let mut assigned = [0usize; 3];
    let mut seeded = [false; 3];
    let nonzero = ratios.iter().filter(|&&r| r > 0.0).count();
    let mut out = BTreeMap::new();
    for (i, (name, size)) in order.iter().enumerate() {
        let deficit = |s: Split| ratios[s.index()] * total as f64 - assigned[s.index()] as f64;
        let must_seed = order.len() - i <= Split::ALL.iter().filter(|s| !seeded[s.index()] && ratios[s.index()] > 0.0).count()
            && order.len() >= nonzero;
        let candidates: Vec<Split> = Split::ALL
            .into_iter()
            .filter(|s| ratios[s.index()] > 0.0 && (!must_seed || !seeded[s.index()]))
            .collect();
        let pick = candidates
            .into_iter()
            .max_by(|a, b| deficit(*a).total_cmp(&deficit(*b)).then(b.index().cmp(&a.index())))
            .unwrap_or(Split::Train);
        assigned[pick.index()] += size;
        seeded[pick.index()] = true;
        out.insert((*name).clone(), pick);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sizes(v: &[(&str, usize)]) -> BTreeMap<String, usize> {
        v.iter().map(|(k, n)| (k.to_string(), *n)).collect()
    }

    #[test]
    fn ten_equal_sequences_split_seven_two_one() {
        let s: BTreeMap<String, usize> = (0..10).map(|i| (format!("s{i}"), 50)).collect();
        let a = assign_sequences(&s, DEFAULT_RATIOS);
        let count = |sp| a.values().filter(|&&x| x == sp).count();
        assert_eq!((count(Split::Train), count(Split::Val), count(Split::Test)), (7, 2, 1));
    }

    #[test]
    fn three_sequences_fill_every_split() {
        let a = assign_sequences(&sizes(&[("a", 500), ("b", 20), ("c", 10)]), DEFAULT_RATIOS);
        let mut got: Vec<Split> = a.values().copied().collect();
        got.sort();
        assert_eq!(got, vec![Split::Train, Split::Val, Split::Test]);
    }

    proptest! {
        #[test]
        fn assignment_is_order_independent_and_near_ratio(
            seqs in proptest::collection::btree_map("[a-z]{1,6}", 1usize..40, 3..40)
        ) {
            let a = assign_sequences(&seqs, DEFAULT_RATIOS);
            prop_assert_eq!(a.len(), seqs.len());
            // Every split is used when there are >= 3 sequences.
            for sp in Split::ALL {
                prop_assert!(a.values().any(|&x| x == sp), "{:?} empty", sp);
            }
            // Train's share is within one (largest) sequence of its target, except that val
            // and test take at least one sequence each, which can cap train below that: at
            // most everything but the two smallest sequences.
            let total: usize = seqs.values().sum();
            let largest = *seqs.values().max().unwrap();
            let mut by_size: Vec<usize> = seqs.values().copied().collect();
            by_size.sort_unstable();
            let cap = total - by_size[0] - by_size[1];
            let train: usize = seqs.iter().filter(|(k, _)| a[*k] == Split::Train).map(|(_, v)| v).sum();
            let target = 0.7 * total as f64;
            prop_assert!(train as f64 <= target + largest as f64 + 1e-9, "train {} of {}", train, total);
            prop_assert!(train as f64 >= (target - largest as f64).min(cap as f64) - 1e-9, "train {} of {} (cap {})", train, total, cap);
        }
    }
}
