//! Float helpers for per-pixel code.

/// floor(x) as an integer without a libm call (x86-64 without SSE4.1 has no
/// rounding instruction); exact for |x| < 2^31, and 0 for NaN as
/// `x.floor() as i32` gives.
#[inline]
pub fn floor_i32(x: f32) -> i32 {
    let t = x as i32;
    t - i32::from((t as f32) > x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i32_is_floor() {
        for x in [
            -3.5f32,
            -3.0,
            -0.25,
            -0.0,
            0.0,
            0.25,
            2.0,
            2.999,
            1e6 + 0.5,
            -1e9,
            f32::NAN,
        ] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }
}
