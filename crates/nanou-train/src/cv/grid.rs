//! A point of the (temperature, α) grid.

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// One distillation setting under test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// Distillation temperature T (> 0).
    pub temperature: f32,
    /// Weight α of the distillation term, in [0, 1].
    pub alpha: f32,
}

impl GridPoint {
    /// Checked constructor.
    pub fn new(temperature: f32, alpha: f32) -> Result<Self> {
        if !(temperature > 0.0 && temperature.is_finite()) {
            return Err(TrainError::Config { field: "temperatures", reason: format!("{temperature} must be positive") });
        }
        if !(0.0..=1.0).contains(&alpha) {
            return Err(TrainError::Config { field: "alphas", reason: format!("{alpha} is outside [0, 1]") });
        }
        Ok(Self { temperature, alpha })
    }

    /// Stable name used in file names: `T4_a0.5` (shortest decimal forms).
    pub fn id(&self) -> String {
        format!("T{}_a{}", self.temperature, self.alpha)
    }

    /// The full grid `temperatures × alphas`, in that nesting order, duplicates removed.
    pub fn grid(temperatures: &[f32], alphas: &[f32]) -> Result<Vec<Self>> {
        let mut out: Vec<Self> = Vec::new();
        for &t in temperatures {
            for &a in alphas {
                let p = Self::new(t, a)?;
                if !out.iter().any(|q| q.id() == p.id()) {
                    out.push(p);
                }
            }
        }
        if out.is_empty() {
            return Err(TrainError::Config { field: "temperatures/alphas", reason: "the grid is empty".into() });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_use_shortest_decimals_and_grid_nests_temperature_outside() {
        let g = GridPoint::grid(&[2.0, 4.0], &[0.3, 0.5, 0.3]).unwrap();
        let ids: Vec<String> = g.iter().map(GridPoint::id).collect();
        assert_eq!(ids, ["T2_a0.3", "T2_a0.5", "T4_a0.3", "T4_a0.5"]);
        assert!(GridPoint::new(0.0, 0.5).unwrap_err().to_string().contains("temperatures"));
        assert!(GridPoint::new(2.0, 1.5).unwrap_err().to_string().contains("alphas"));
    }
}
