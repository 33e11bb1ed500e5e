//! Ranking (T, α) points by their scores over the folds.

use serde::{Deserialize, Serialize};

use crate::cv::grid::GridPoint;
use crate::error::{Result, TrainError};

/// One point's place in the ranking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RankedPoint {
    /// 1-based rank.
    pub rank: usize,
    /// Grid point name.
    pub point: String,
    /// Temperature.
    pub temperature: f32,
    /// α.
    pub alpha: f32,
    /// Mean F0.5 over the folds (the ranking key).
    pub mean_f05: f64,
    /// Mean mIoU over the folds (the tie-break).
    pub mean_miou: f64,
    /// Per-fold F0.5, by fold index.
    pub f05: Vec<f64>,
    /// Per-fold mIoU, by fold index.
    pub miou: Vec<f64>,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Ranks `grid` by mean F0.5 over folds `0..k` (descending), ties by mean mIoU (descending),
/// then by name. `score(point, fold)` gives that fold's (F0.5, mIoU); every one must exist,
/// the missing ones are listed in the error.
pub fn rank(grid: &[GridPoint], k: usize, score: impl Fn(&GridPoint, usize) -> Option<(f64, f64)>) -> Result<Vec<RankedPoint>> {
    let mut missing = Vec::new();
    let mut ranked = Vec::with_capacity(grid.len());
    for p in grid {
        let id = p.id();
        let mut f05 = Vec::with_capacity(k);
        let mut miou = Vec::with_capacity(k);
        for fold in 0..k {
            match score(p, fold) {
                Some((f, m)) => {
                    f05.push(f);
                    miou.push(m);
                }
                None => missing.push(format!("{id}_fold{fold}")),
            }
        }
        let (mean_f05, mean_miou) = (mean(&f05), mean(&miou));
        ranked.push(RankedPoint { rank: 0, point: id, temperature: p.temperature, alpha: p.alpha, mean_f05, mean_miou, f05, miou });
    }
    if !missing.is_empty() {
        return Err(TrainError::MissingResults(missing));
    }
    ranked.sort_by(|a, b| b.mean_f05.total_cmp(&a.mean_f05).then(b.mean_miou.total_cmp(&a.mean_miou)).then(a.point.cmp(&b.point)));
    for (i, r) in ranked.iter_mut().enumerate() {
        r.rank = i + 1;
    }
    Ok(ranked)
}

/// A plain-text table of the ranking.
pub fn ranking_table(ranked: &[RankedPoint]) -> String {
    let mut s = format!("{:>4}  {:<12} {:>6} {:>5}  {:>9}  {:>9}  per-fold F0.5\n", "rank", "point", "T", "α", "mean F0.5", "mean mIoU");
    for r in ranked {
        let folds: Vec<String> = r.f05.iter().map(|v| format!("{v:.4}")).collect();
        s += &format!(
            "{:>4}  {:<12} {:>6} {:>5}  {:>9.4}  {:>9.4}  {}\n",
            r.rank,
            r.point,
            r.temperature,
            r.alpha,
            r.mean_f05,
            r.mean_miou,
            folds.join(" ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn table(v: &[(&GridPoint, usize, f64, f64)]) -> BTreeMap<(String, usize), (f64, f64)> {
        v.iter().map(|(p, f, a, b)| ((p.id(), *f), (*a, *b))).collect()
    }

    #[test]
    fn mean_f05_ranks_and_miou_breaks_ties() {
        let g = GridPoint::grid(&[2.0, 4.0, 8.0], &[0.5]).unwrap();
        // T2: F0.5 mean 0.6; T4: mean 0.7; T8: mean 0.6 but higher mIoU than T2.
        let s = table(&[
            (&g[0], 0, 0.5, 0.4),
            (&g[0], 1, 0.7, 0.4),
            (&g[1], 0, 0.7, 0.1),
            (&g[1], 1, 0.7, 0.1),
            (&g[2], 0, 0.6, 0.5),
            (&g[2], 1, 0.6, 0.5),
        ]);
        let r = rank(&g, 2, |p, f| s.get(&(p.id(), f)).copied()).unwrap();
        let order: Vec<&str> = r.iter().map(|x| x.point.as_str()).collect();
        assert_eq!(order, ["T4_a0.5", "T8_a0.5", "T2_a0.5"]);
        assert_eq!(r.iter().map(|x| x.rank).collect::<Vec<_>>(), [1, 2, 3]);
        assert!((r[2].mean_f05 - 0.6).abs() < 1e-12);
        assert!(ranking_table(&r).lines().nth(1).unwrap().contains("T4_a0.5"));
    }

    #[test]
    fn missing_results_are_listed() {
        let g = GridPoint::grid(&[2.0], &[0.5]).unwrap();
        let s = table(&[(&g[0], 0, 0.5, 0.5)]);
        let err = rank(&g, 2, |p, f| s.get(&(p.id(), f)).copied()).unwrap_err().to_string();
        assert!(err.starts_with("no result yet for T2_a0.5_fold1:"), "{err}");
    }
}
