//! The profiling examples' random numbers: xorshift64 (Marsaglia 2003, J. Stat. Softw. 8, 14),
//! uniform in [0, 1) from the top 53 bits. Not for science; reproducible and dependency-free.

/// A generator of uniform numbers in [0, 1) seeded with `seed` (non-zero).
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
