//! `--force` never deletes: the old output moves to `NAME.old-<UTC time>` beside it.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use crate::error::{Error, Result};
use crate::temp_name::file_name;

/// Moves `path` to `NAME.old-YYYYMMDD-HHMMSS` (with `-2`, `-3`, … if that is taken) and returns
/// where it went.
pub fn set_aside(path: &Path) -> Result<PathBuf> {
    let base = format!("{}.old-{}", file_name(path)?, utc_stamp(SystemTime::now()));
    let free = (1..)
        .map(|k| path.with_file_name(if k == 1 { base.clone() } else { format!("{base}-{k}") }))
        .find(|p| p.symlink_metadata().is_err())
        .expect("an unbounded range has a free name");
    std::fs::rename(path, &free).map_err(Error::io("move aside", path))?;
    Ok(free)
}

/// `YYYYMMDD-HHMMSS` in UTC (sorts by time; no time-zone surprises across machines).
fn utc_stamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// Gregorian date of a day count since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn stamps_match_known_dates() {
        // Hand-checked: 0 is 1970-01-01 00:00:00; 951_782_400 is 2000-02-29 00:00:00 (leap day);
        // 1_767_225_599 is 2025-12-31 23:59:59.
        let at = |s| utc_stamp(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "19700101-000000");
        assert_eq!(at(951_782_400), "20000229-000000");
        assert_eq!(at(1_767_225_599), "20251231-235959");
    }

    #[test]
    fn moves_aside_without_deleting_and_never_reuses_a_name() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let mut moved = Vec::new();
        for k in 0..3 {
            std::fs::create_dir(&out).unwrap();
            std::fs::write(out.join("f"), [k]).unwrap();
            moved.push(set_aside(&out).unwrap());
        }
        assert!(!out.exists());
        for (k, p) in moved.iter().enumerate() {
            assert!(p.file_name().unwrap().to_str().unwrap().starts_with("run.old-"), "{}", p.display());
            assert_eq!(std::fs::read(p.join("f")).unwrap(), [k as u8]);
        }
    }
}
