//! The per-epoch metrics table (`metrics.csv`), rewritten from the history after every epoch so
//! that a resumed run produces the same file as an uninterrupted one.

use std::path::Path;

use crate::store::atomic_write::write_atomic;
use crate::store::checkpoint::EpochRecord;
use crate::error::Result;

/// Writes `epoch,train_loss,val_loss,val_miou,lr,seconds` rows.
pub fn write_metrics_csv(path: &Path, history: &[EpochRecord]) -> Result<()> {
    let mut text = String::from("epoch,train_loss,val_loss,val_miou,lr,seconds\n");
    for r in history {
        text.push_str(&format!("{},{:.6},{:.6},{:.6},{:e},{:.3}\n", r.epoch, r.train_loss, r.val_loss, r.val_miou, r.lr, r.seconds));
    }
    write_atomic(path, text.as_bytes())
}
