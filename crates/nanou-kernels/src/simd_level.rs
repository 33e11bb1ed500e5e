//! The SIMD builds of the fast paths, by name (what `cpu` selects and `x86::detect` finds).

/// A build of the fast paths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdLevel {
    /// The baseline target's instructions (SSE2 on x86-64; what MCUs run).
    Portable,
    /// x86-64 AVX2 (256-bit integer lanes; the pointwise conv as VPMADDWD over 16-bit pairs).
    Avx2,
    /// x86-64 AVX-512 F, DQ, BW and VL (512-bit lanes, byte and word ops).
    Avx512,
    /// [`SimdLevel::Avx512`] plus VNNI: the pointwise conv as 4-byte dot products (VPDPBUSD).
    Avx512Vnni,
}

impl SimdLevel {
    /// Every level, lowest first.
    pub const ALL: [SimdLevel; 4] = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512, SimdLevel::Avx512Vnni];

    /// The name `NANOU_SIMD` and [`SimdLevel::parse`] use: `portable`, `avx2`, `avx512`,
    /// `avx512vnni`.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Portable => "portable",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
            SimdLevel::Avx512Vnni => "avx512vnni",
        }
    }

    /// The level named `name` ([`SimdLevel::name`]), or `None`.
    pub fn parse(name: &str) -> Option<SimdLevel> {
        SimdLevel::ALL.into_iter().find(|l| l.name() == name)
    }
}
