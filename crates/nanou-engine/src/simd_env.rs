//! `NANOU_SIMD`: forces the kernels' SIMD build for a process (benchmarks, bit-exactness checks).

use nanou_kernels::SimdLevel;

use crate::error::{EngineError, Result};

/// The environment variable [`apply_simd_env`] reads.
pub const SIMD_ENV: &str = "NANOU_SIMD";

/// Sets the kernels' SIMD level from `NANOU_SIMD` (`portable`, `avx2`, `avx512`, `avx512vnni`; unset or
/// empty: the best the CPU has) and returns the level that runs. A name that is not a level,
/// or a level this CPU lacks, is an error rather than a silent fallback.
pub fn apply_simd_env() -> Result<SimdLevel> {
    match std::env::var(SIMD_ENV) {
        Ok(v) if !v.is_empty() => apply_simd_name(&v),
        Ok(_) | Err(std::env::VarError::NotPresent) => Ok(nanou_kernels::simd_level()),
        Err(e) => Err(EngineError::Simd(format!("{SIMD_ENV}: {e}"))),
    }
}

/// [`apply_simd_env`] for the value `name`.
pub fn apply_simd_name(name: &str) -> Result<SimdLevel> {
    let names: Vec<&str> = SimdLevel::ALL.iter().map(|l| l.name()).collect();
    let level = SimdLevel::parse(name)
        .ok_or_else(|| EngineError::Simd(format!("{SIMD_ENV}={name:?} is not one of {}", names.join(", "))))?;
    nanou_kernels::set_simd_level(level).map_err(|e| EngineError::Simd(format!("{SIMD_ENV}={name}: {e}")))?;
    Ok(level)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_and_unsupported_levels_are_errors() {
        let e = apply_simd_name("sse9").unwrap_err().to_string();
        assert!(e.contains("\"sse9\" is not one of portable, avx2, avx512, avx512vnni"), "{e}");
        let best = nanou_kernels::best_simd_level();
        for level in SimdLevel::ALL {
            let r = apply_simd_name(level.name());
            assert_eq!(r.is_ok(), level <= best, "{level:?} on a CPU whose best is {best:?}");
        }
        nanou_kernels::set_simd_level(best).unwrap();
    }
}
