//! Grouped K-fold cross-validation over sequences, with an early-stopping subset per fold.
//!
//! Neighbouring frames of one sequence are near-duplicates, so folds are made of whole
//! sequences: a sequence is scored in exactly one fold and never trains the model that scores
//! it. Within each fold's training part a few whole sequences are held apart for early
//! stopping and LR scheduling, so the scored fold never steers training either.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::DataError;

/// Default share of a fold's training frames held apart for early stopping.
pub const DEFAULT_EARLY_STOP_FRACTION: f64 = 0.2;

/// One fold: three disjoint sets of sequence ids, each sorted.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fold {
    /// Fold index, 0-based.
    pub index: usize,
    /// Sequences scored by this fold's models.
    pub scored: Vec<String>,
    /// Sequences used for early stopping (validation during training).
    pub early_stop: Vec<String>,
    /// Sequences the models train on.
    pub train: Vec<String>,
}

/// Splits sequences (id → frame count) into `k` folds of balanced frame counts.
///
/// Deterministic and independent of map order: sequences are taken largest first (ties by
/// name), each to the fold with the fewest frames so far (ties: lowest index). The
/// early-stopping subset of fold `i` is drawn from the other folds' sequences, smallest first,
/// until it holds `early_stop_fraction` of their frames (at least one sequence, and at least
/// one sequence is left to train on).
///
/// Errors: `k < 2`, a fraction outside (0, 1), or too few sequences: a fold's training part
/// needs one sequence to train on and one to stop on, so `k + 1` at least (4 for k = 2). A fold
/// never scores more than `n − 2` of the `n` sequences.
pub fn grouped_k_fold(sizes: &BTreeMap<String, usize>, k: usize, early_stop_fraction: f64) -> Result<Vec<Fold>, DataError> {
    if k < 2 {
        return Err(DataError::InvalidParameter { field: "k", reason: format!("{k} folds; cross-validation needs k ≥ 2") });
    }
    if !(early_stop_fraction > 0.0 && early_stop_fraction < 1.0) {
        return Err(DataError::InvalidParameter {
            field: "early_stop_fraction",
            reason: format!("{early_stop_fraction} is outside (0, 1)"),
        });
    }
    let scored = assign_folds(sizes, k)?;
    scored
        .into_iter()
        .enumerate()
        .map(|(index, scored)| {
            let rest: Vec<(&String, usize)> = sizes.iter().filter(|(s, _)| !scored.contains(s)).map(|(s, &n)| (s, n)).collect();
            if rest.len() < 2 {
                return Err(DataError::InvalidParameter {
                    field: "k",
                    reason: format!(
                        "fold {index} leaves {} sequence(s) outside it; each fold needs ≥ 2 (one to train, one to stop on): use a smaller k or more sequences",
                        rest.len()
                    ),
                });
            }
            let (early_stop, train) = hold_apart(rest, early_stop_fraction);
            Ok(Fold { index, scored, early_stop, train })
        })
        .collect()
}

/// The scored sequences of each fold (balanced by frames).
fn assign_folds(sizes: &BTreeMap<String, usize>, k: usize) -> Result<Vec<Vec<String>>, DataError> {
    let n = sizes.len();
    // A fold may score at most n − 2 sequences (two stay outside it), so k folds hold all n
    // only if k·(n − 2) ≥ n; with n ≥ k + 1 that is n ≥ 4 for k = 2 and n ≥ k + 1 beyond.
    let need = (k + 1..).find(|&m| k * (m - 2) >= m).expect("exists for k ≥ 2");
    if n < need {
        return Err(DataError::InvalidParameter {
            field: "k",
            reason: format!("{n} sequences cannot make {k} folds that each leave a training part (need ≥ {need})"),
        });
    }
    let cap = n - 2;
    let mut order: Vec<(&String, usize)> = sizes.iter().map(|(s, &n)| (s, n)).collect();
    order.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let mut folds: Vec<(usize, Vec<String>)> = vec![(0, Vec::new()); k];
    for (seq, n) in order {
        // Fewest frames first; among equals, fewest sequences, so k equal sequences spread out.
        let target = (0..k)
            .filter(|&i| folds[i].1.len() < cap)
            .min_by_key(|&i| (folds[i].0, folds[i].1.len(), i))
            .expect("k·cap ≥ n leaves a fold with room");
        folds[target].0 += n;
        folds[target].1.push(seq.clone());
    }
    Ok(folds
        .into_iter()
        .map(|(_, mut s)| {
            s.sort();
            s
        })
        .collect())
}

/// Splits a training part into (early-stop, train) sequence lists, both sorted.
fn hold_apart(mut rest: Vec<(&String, usize)>, fraction: f64) -> (Vec<String>, Vec<String>) {
    let total: usize = rest.iter().map(|x| x.1).sum();
    rest.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(b.0)));
    let mut held = 0usize;
    let mut early_stop = Vec::new();
    let mut train = Vec::new();
    for (i, (seq, n)) in rest.iter().enumerate() {
        let last = i + 1 == rest.len();
        let want_more = early_stop.is_empty() || (held as f64) < fraction * total as f64;
        if want_more && !last {
            held += n;
            early_stop.push((*seq).clone());
        } else {
            train.push((*seq).clone());
        }
    }
    early_stop.sort();
    train.sort();
    (early_stop, train)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;

    fn sizes(v: &[(&str, usize)]) -> BTreeMap<String, usize> {
        v.iter().map(|(s, n)| (s.to_string(), *n)).collect()
    }

    #[test]
    fn hand_computed_four_sequences_two_folds() {
        // Largest first: a(40)→0, b(30)→1, c(20)→1 (30 < 40), d(10)→0 (50 = 50, lower index).
        let f = grouped_k_fold(&sizes(&[("a", 40), ("b", 30), ("c", 20), ("d", 10)]), 2, 0.2).unwrap();
        assert_eq!(f[0].scored, vec!["a", "d"]);
        assert_eq!(f[1].scored, vec!["b", "c"]);
        // Fold 0 trains on {b, c}: the smaller (c) stops, b trains.
        assert_eq!((f[0].early_stop.clone(), f[0].train.clone()), (vec!["c".to_string()], vec!["b".to_string()]));
        assert_eq!((f[1].early_stop.clone(), f[1].train.clone()), (vec!["d".to_string()], vec!["a".to_string()]));
    }

    #[test]
    fn too_few_sequences_and_bad_k_are_named_errors() {
        let s = sizes(&[("a", 1), ("b", 1)]);
        assert!(grouped_k_fold(&s, 3, 0.2).unwrap_err().to_string().contains("need ≥ 4"));
        // k = 2 with 3 sequences: one fold would score two and train on a single one.
        let three = sizes(&[("a", 1), ("b", 1), ("c", 1)]);
        assert!(grouped_k_fold(&three, 2, 0.2).unwrap_err().to_string().contains("need ≥ 4"));
        assert!(grouped_k_fold(&sizes(&[("a", 1), ("b", 1), ("c", 1), ("d", 1)]), 3, 0.2).is_ok());
        assert!(grouped_k_fold(&s, 1, 0.2).unwrap_err().to_string().contains("k ≥ 2"));
        assert!(grouped_k_fold(&s, 2, 1.0).unwrap_err().to_string().contains("early_stop_fraction"));
    }

    proptest! {
        #[test]
        fn no_sequence_in_two_folds_and_early_stop_is_disjoint_from_scored(
            counts in proptest::collection::vec(1usize..50, 3..30),
            k in 2usize..6,
        ) {
            // Enough sequences for every fold to keep two outside it (see `assign_folds`).
            prop_assume!(k * (counts.len() - 2) >= counts.len() && counts.len() > k);
            let s: BTreeMap<String, usize> = counts.iter().enumerate().map(|(i, &n)| (format!("seq{i:02}"), n)).collect();
            let folds = grouped_k_fold(&s, k, DEFAULT_EARLY_STOP_FRACTION).unwrap();
            prop_assert_eq!(folds.len(), k);
            let mut scored_once = BTreeMap::new();
            for f in &folds {
                for seq in &f.scored {
                    prop_assert!(scored_once.insert(seq.clone(), f.index).is_none(), "{} scored twice", seq);
                }
                let (sc, es, tr): (BTreeSet<_>, BTreeSet<_>, BTreeSet<_>) =
                    (f.scored.iter().collect(), f.early_stop.iter().collect(), f.train.iter().collect());
                prop_assert!(sc.is_disjoint(&es) && sc.is_disjoint(&tr) && es.is_disjoint(&tr));
                prop_assert!(!sc.is_empty() && !es.is_empty() && !tr.is_empty());
                // The three parts cover every sequence.
                prop_assert_eq!(sc.len() + es.len() + tr.len(), s.len());
            }
            // Every sequence is scored by exactly one fold.
            prop_assert_eq!(scored_once.len(), s.len());
        }
    }
}
