//! LWIR band radiance: Planck's law integrated over 8-14 um (RIG.md thermal).

const H: f64 = 6.626_070_15e-34;
const C: f64 = 299_792_458.0;
const K: f64 = 1.380_649e-23;

/// Band radiance L(T) over 8-14 um (W / m^2 / sr) of a black body at `t_k` kelvin.
pub fn band_radiance(t_k: f64) -> f64 {
    // Simpson's rule over 8..14 um with 600 intervals
    let (a, b, n) = (8e-6, 14e-6, 600usize);
    let h = (b - a) / n as f64;
    let f = |l: f64| 2.0 * H * C * C / l.powi(5) / ((H * C / (l * K * t_k)).exp() - 1.0);
    let mut s = f(a) + f(b);
    for i in 1..n {
        let l = a + i as f64 * h;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(l);
    }
    s * h / 3.0
}

/// A table for fast L(T) and its inverse over 150-450 K.
#[derive(Clone, Debug)]
pub struct RadianceTable {
    t0_k: f64,
    step_k: f64,
    radiance: Vec<f64>,
}

impl Default for RadianceTable {
    fn default() -> Self {
        let (t0_k, step_k, n) = (150.0, 0.05, 6001);
        RadianceTable {
            t0_k,
            step_k,
            radiance: (0..n)
                .map(|i| band_radiance(t0_k + i as f64 * step_k))
                .collect(),
        }
    }
}

impl RadianceTable {
    /// L(T) by linear interpolation.
    pub fn radiance(&self, t_k: f64) -> f64 {
        let u = ((t_k - self.t0_k) / self.step_k).clamp(0.0, (self.radiance.len() - 1) as f64);
        let i = (u.floor() as usize).min(self.radiance.len() - 2);
        let f = u - i as f64;
        self.radiance[i] * (1.0 - f) + self.radiance[i + 1] * f
    }

    /// Brightness temperature (K) of a band radiance.
    pub fn brightness_temperature_k(&self, l: f64) -> f64 {
        let r = &self.radiance;
        let i = r.partition_point(|&x| x < l).clamp(1, r.len() - 1);
        let (a, b) = (r[i - 1], r[i]);
        let f = if b > a {
            ((l - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.t0_k + (i as f64 - 1.0 + f) * self.step_k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_radiance_matches_rig_values() {
        // RIG.md: 35.15 at 0 C, 49.37 at 20 C, 57.61 at 30 C, 66.61 at 40 C, 76.39 at 50 C
        for (c, want) in [
            (0.0, 35.15),
            (20.0, 49.37),
            (30.0, 57.61),
            (40.0, 66.61),
            (50.0, 76.39),
        ] {
            let got = band_radiance(273.15 + c);
            assert!((got - want).abs() < 0.05, "{c} C: {got} vs {want}");
        }
    }

    #[test]
    fn table_inverts() {
        let t = RadianceTable::default();
        for k in [250.0, 293.15, 310.0, 330.0] {
            let back = t.brightness_temperature_k(t.radiance(k));
            assert!((back - k).abs() < 1e-3, "{k} -> {back}");
        }
    }
}
