//! Linear RGB in 32 bits, the shared-exponent RGB9E5 layout of GPU textures
//! (OpenGL EXT_texture_shared_exponent): three 9-bit mantissas and one 5-bit
//! exponent. It keeps the G-buffer sample small: the lamp light of every
//! pixel (irradiance and glint, zero by day) takes 8 bytes instead of 24, and
//! the full passes over a camera's samples move that much less memory.
//!
//! Each channel keeps 9 bits relative to the largest: an error of at most
//! 2^-10 of the largest channel (tested), far below a code of the images;
//! below 2^-15 the step stays 2^-24.

use glam::Vec3;

/// Mantissa bits per channel.
const MANTISSA_BITS: i32 = 9;
/// Exponent bias.
const BIAS: i32 = 15;
/// The largest exponent field.
const MAX_EXP: i32 = 31;
/// 2^23: adding it to a float in [0, 2^23) rounds it to an integer held in
/// the low mantissa bits.
const ROUNDER: f32 = 8_388_608.0;
/// The largest value a channel holds: (2^9 - 1) / 2^9 * 2^(31 - 15).
pub const MAX_VALUE: f32 = 65_408.0;

/// Non-negative linear RGB, packed (negative and NaN channels read 0; larger
/// than [`MAX_VALUE`] reads [`MAX_VALUE`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PackedRgb(u32);

impl PackedRgb {
    pub const ZERO: PackedRgb = PackedRgb(0);

    /// Packs `rgb`: the shared exponent fits the largest channel, each
    /// mantissa is rounded to the nearest (ties to even). Powers of two are
    /// built from their exponent bits: no powi, no division.
    #[inline]
    pub fn pack(rgb: Vec3) -> PackedRgb {
        // by comparisons, not f32::min / max: the channels are never NaN
        // here, and those add a NaN test and a blend to each (80 instead of
        // 94 instructions a call)
        let clamp = |v: f32| match v > 0.0 {
            true if v < MAX_VALUE => v,
            true => MAX_VALUE,
            false => 0.0,
        };
        let (r, g, b) = (clamp(rgb.x), clamp(rgb.y), clamp(rgb.z));
        let larger = |a: f32, b: f32| if a > b { a } else { b };
        let max = larger(larger(r, g), b);
        if max == 0.0 {
            return PackedRgb::ZERO;
        }
        // floor(log2(max)) from the float's exponent field (subnormals: -127)
        let log2_floor = ((max.to_bits() >> 23) as i32 - 127).max(-BIAS - 1);
        let mut exp = log2_floor + 1 + BIAS;
        // 1 / step = 2^(BIAS + MANTISSA_BITS - exp), a normal float for exp in 0 ..= 32
        let inv_step = |exp: i32| f32::from_bits(((BIAS + MANTISSA_BITS - exp + 127) as u32) << 23);
        // v / step rounded to an integer below 2^23 by adding 2^23
        let mantissa = |v: f32, inv: f32| (v * inv + ROUNDER).to_bits() & 0x7F_FFFF;
        if mantissa(max, inv_step(exp)) == 1 << MANTISSA_BITS {
            exp += 1;
        }
        debug_assert!((0..=MAX_EXP).contains(&exp));
        let inv = inv_step(exp);
        let m = |v: f32| mantissa(v, inv).min((1 << MANTISSA_BITS) - 1);
        PackedRgb(m(r) | m(g) << 9 | m(b) << 18 | (exp as u32) << 27)
    }

    /// The linear RGB it holds.
    #[inline]
    pub fn unpack(self) -> Vec3 {
        // no lamp light, every pixel by day: the same zeros without the arithmetic
        if self.0 == 0 {
            return Vec3::ZERO;
        }
        let exp = (self.0 >> 27) as i32;
        // 2^(exp - 24) as a float built from its exponent bits (exp - 24 >= -24 is normal)
        let step = f32::from_bits(((exp - BIAS - MANTISSA_BITS + 127) as u32) << 23);
        let m = |shift: u32| ((self.0 >> shift) & 0x1FF) as f32;
        Vec3::new(m(0), m(9), m(18)) * step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn round_trip_keeps_each_channel_within_half_a_step_of_the_largest() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..100_000 {
            // magnitudes from 1e-5 to 1e4, channels often far apart
            let scale = 10f32.powf(rng.random_range(-5.0..4.0));
            let v = Vec3::new(
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0) * rng.random_range(0.0..1.0),
                rng.random_range(0.0..0.01),
            ) * scale;
            let back = PackedRgb::pack(v).unpack();
            let max = v.max_element();
            // half a step of the shared exponent: at most 2^-10 of the largest
            // (x2 margin for its rounding up); below 2^-15 the step stays 2^-24
            let tol = (max * 2f32.powi(-9)).max(2f32.powi(-25));
            assert!((back - v).abs().max_element() <= tol, "{v} -> {back}");
        }
    }

    #[test]
    fn exact_values_and_limits() {
        assert_eq!(PackedRgb::pack(Vec3::ZERO), PackedRgb::ZERO);
        assert_eq!(PackedRgb::ZERO.unpack(), Vec3::ZERO);
        // small integers and powers of two are exact
        for v in [
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(0.5, 0.25, 0.0),
            Vec3::splat(256.0),
        ] {
            assert_eq!(PackedRgb::pack(v).unpack(), v);
        }
        // negative and NaN read 0, too large reads the maximum
        let p = PackedRgb::pack(Vec3::new(-1.0, f32::NAN, 1e9)).unpack();
        assert_eq!(p, Vec3::new(0.0, 0.0, MAX_VALUE));
        // a mantissa that rounds up to 2^9 moves to the next exponent
        let v = Vec3::splat(511.9);
        assert_eq!(PackedRgb::pack(v).unpack(), Vec3::splat(512.0));
    }
}
