//! Seed derivation: every subsystem draws from its own stream derived from
//! (master seed, sequence, purpose), with a portable generator (ChaCha8).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// splitmix64 finaliser: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A seed derived from a master seed and a path of stream labels.
pub fn derive_seed(master: u64, path: &[u64]) -> u64 {
    path.iter()
        .fold(mix64(master), |acc, &p| mix64(acc ^ mix64(p)))
}

/// A stable 64-bit label for a purpose string (FNV-1a), for use in [`derive_seed`].
pub fn purpose(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// A generator for (master, path).
pub fn stream(master: u64, path: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(master, path))
}

/// A uniform number in [0, 1) from an integer key, for per-pixel noise without state.
pub fn hash_unit(key: u64) -> f32 {
    (mix64(key) >> 40) as f32 / (1u64 << 24) as f32
}

/// A standard normal number from an integer key (Box-Muller on two hashed uniforms).
pub fn hash_normal(key: u64) -> f32 {
    let u1 = hash_unit(key).max(1e-7);
    let u2 = hash_unit(key ^ 0x5151_5151_5151_5151);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Three approximately standard normal numbers from one integer key: each the
/// sum of four 16-bit uniforms (Irwin-Hall, scaled to unit variance; tails cut
/// at +-3.46 sigma). For per-pixel sensor noise, where Box-Muller is too slow.
#[inline]
pub fn hash_normal3_fast(key: u64) -> [f32; 3] {
    let (a, b) = (mix64(key), mix64(key ^ 0xA5A5_A5A5_A5A5_A5A5));
    let lanes = |h: u64, i: u32| ((h >> (16 * i)) & 0xFFFF) as f32;
    let sum = |x: [f32; 4]| (x[0] + x[1] + x[2] + x[3]) / 65536.0 - 2.0;
    // sqrt(3): four U(0, 1) sum to variance 1/3
    const SQRT3: f32 = 1.732_050_8;
    [
        sum([lanes(a, 0), lanes(a, 1), lanes(a, 2), lanes(a, 3)]) * SQRT3,
        sum([lanes(b, 0), lanes(b, 1), lanes(b, 2), lanes(b, 3)]) * SQRT3,
        sum([lanes(a, 0), lanes(b, 1), lanes(a, 2), lanes(b, 3)].map(|v| 65535.0 - v)) * SQRT3,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, &[1, purpose("lidar")]).random();
        let b: u64 = stream(7, &[1, purpose("lidar")]).random();
        let c: u64 = stream(7, &[2, purpose("lidar")]).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn hash_normal_has_unit_variance() {
        let n = 200_000u64;
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for k in 0..n {
            let x = hash_normal(k) as f64;
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // standard error of the mean ~ 0.0022, of the variance ~ 0.003
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }

    #[test]
    fn fast_normals_have_zero_mean_and_unit_variance() {
        let n = 100_000u64;
        for lane in 0..3 {
            let (mut s, mut s2) = (0.0f64, 0.0f64);
            for k in 0..n {
                let x = hash_normal3_fast(k)[lane] as f64;
                s += x;
                s2 += x * x;
            }
            let mean = s / n as f64;
            let var = s2 / n as f64 - mean * mean;
            assert!(mean.abs() < 0.015, "lane {lane} mean {mean}");
            assert!((var - 1.0).abs() < 0.02, "lane {lane} var {var}");
        }
    }
}
