//! Numbers that depend only on their key: the seeded noise and losses that every process of a
//! run draws alike without sharing a stream.

/// A standard normal number that depends only on its key (Box-Muller on two hashed
/// uniforms): noise that every process of a run draws alike without sharing a stream.
pub fn keyed_normal(seed: u64, stream: u64, vehicle: u64, index: u64) -> f64 {
    let h = mix64(seed ^ mix64(stream ^ mix64(vehicle ^ mix64(index))));
    let u1 = ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let u2 = ((mix64(h) >> 11) as f64) / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
