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

/// Bits of one key's hash that pick one of [`hash_normal3_fast`]'s quantiles.
const QUANTILE_BITS: u32 = 12;
const QUANTILES: usize = 1 << QUANTILE_BITS;

/// Four standard normal numbers from one integer key: four 12-bit fields
/// of one hash, each picking one of 4096 equiprobable quantiles of the
/// normal distribution (the bin midpoints, out to +-3.67 sigma). For
/// per-pixel sensor noise, where Box-Muller is too slow: one hash and four
/// table reads.
#[inline]
pub fn hash_normal4_fast(key: u64) -> [f32; 4] {
    let h = mix64(key);
    let q = normal_quantiles();
    let field = |i: u32| q[((h >> (QUANTILE_BITS * i)) as usize) & (QUANTILES - 1)];
    [field(0), field(1), field(2), field(3)]
}

/// The first three of [`hash_normal4_fast`].
#[inline]
pub fn hash_normal3_fast(key: u64) -> [f32; 3] {
    let [a, b, c, _] = hash_normal4_fast(key);
    [a, b, c]
}

/// The midpoints of 4096 equiprobable bins of the standard normal, built on first use.
#[inline]
fn normal_quantiles() -> &'static [f32; QUANTILES] {
    static TABLE: std::sync::OnceLock<Box<[f32; QUANTILES]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        Box::new(std::array::from_fn(|k| {
            inverse_normal_cdf((k as f64 + 0.5) / QUANTILES as f64) as f32
        }))
    })
}

/// The standard normal quantile of probability p in (0, 1): P. J. Acklam's
/// rational approximation (relative error below 1.15e-9), from its published
/// coefficients.
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.024_25;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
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
    fn fast_normals_are_independent_standard_normals() {
        let n = 200_000u64;
        let draws: Vec<[f32; 4]> = (0..n).map(hash_normal4_fast).collect();
        for (k, d) in draws.iter().enumerate().take(1000) {
            assert_eq!(hash_normal3_fast(k as u64), [d[0], d[1], d[2]]);
        }
        for lane in 0..4 {
            let x: Vec<f64> = draws.iter().map(|d| d[lane] as f64).collect();
            let mean = x.iter().sum::<f64>() / n as f64;
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            let kurt = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
            // standard errors: mean 0.0022, variance 0.0032, kurtosis 0.011
            assert!(mean.abs() < 0.01, "lane {lane} mean {mean}");
            assert!((var - 1.0).abs() < 0.015, "lane {lane} var {var}");
            assert!((kurt - 3.0).abs() < 0.06, "lane {lane} kurtosis {kurt}");
            // two-sided tail beyond 2 sigma: 4.55 % (standard error 0.047 %)
            let tail = x.iter().filter(|v| v.abs() > 2.0).count() as f64 / n as f64;
            assert!((tail - 0.0455).abs() < 0.002, "lane {lane} tail {tail}");
        }
        // the lanes are uncorrelated (standard error of a correlation 0.0022)
        for (a, b) in [(0, 1), (1, 2), (0, 2), (2, 3), (0, 3)] {
            let c = draws.iter().map(|d| (d[a] * d[b]) as f64).sum::<f64>() / n as f64;
            assert!(c.abs() < 0.01, "lanes {a} {b}: {c}");
        }
    }

    #[test]
    fn inverse_normal_cdf_gives_the_known_quantiles() {
        // Phi(1) = 0.841344746068543, Phi(1.959963984540054) = 0.975, Phi(-3) = 0.001349898031630
        assert!(inverse_normal_cdf(0.5).abs() < 1e-12);
        assert!((inverse_normal_cdf(0.841_344_746_068_543) - 1.0).abs() < 1e-8);
        assert!((inverse_normal_cdf(0.975) - 1.959_963_984_540_054).abs() < 1e-8);
        assert!((inverse_normal_cdf(0.001_349_898_031_630) + 3.0).abs() < 1e-8);
        assert!((inverse_normal_cdf(0.01) + inverse_normal_cdf(0.99)).abs() < 1e-12);
        // the table's outermost quantile
        let q = normal_quantiles();
        assert!(
            (q[QUANTILES - 1] - 3.6683).abs() < 1e-3,
            "{}",
            q[QUANTILES - 1]
        );
        assert!((q[0] + q[QUANTILES - 1]).abs() < 1e-6);
    }
}
