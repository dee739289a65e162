//! LWIR band radiance: Planck's law integrated over 8-14 um (RIG.md thermal).

use rayon::prelude::*;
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
    /// For the inverse: the radiance axis cut into equal buckets, each
    /// holding the first table index whose radiance reaches the bucket's
    /// start, so a lookup scans a few entries instead of bisecting 6001.
    bucket_start: Vec<u32>,
    /// Buckets per unit radiance, and the radiance of bucket 0's start.
    buckets_per_radiance: f64,
}

/// Buckets of the inverse's index (about 1.5 table entries each).
const BUCKETS: usize = 4096;

impl Default for RadianceTable {
    fn default() -> Self {
        let (t0_k, step_k, n) = (150.0, 0.05, 6001);
        let radiance: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| band_radiance(t0_k + i as f64 * step_k))
            .collect();
        let buckets_per_radiance = BUCKETS as f64 / (radiance[n - 1] - radiance[0]);
        let bucket_start = (0..BUCKETS)
            .map(|b| {
                let start = radiance[0] + b as f64 / buckets_per_radiance;
                radiance.partition_point(|&x| x < start) as u32
            })
            .collect();
        RadianceTable {
            t0_k,
            step_k,
            radiance,
            bucket_start,
            buckets_per_radiance,
        }
    }
}

impl RadianceTable {
    /// L(T) by linear interpolation.
    pub fn radiance(&self, t_k: f64) -> f64 {
        let u = ((t_k - self.t0_k) / self.step_k).clamp(0.0, (self.radiance.len() - 1) as f64);
        // u >= 0: truncation is the floor, without libm's floor call
        let i = (u as usize).min(self.radiance.len() - 2);
        let f = u - i as f64;
        self.radiance[i] * (1.0 - f) + self.radiance[i + 1] * f
    }

    /// Brightness temperature (K) of a band radiance.
    pub fn brightness_temperature_k(&self, l: f64) -> f64 {
        let r = &self.radiance;
        let i = self.first_reaching(l).clamp(1, r.len() - 1);
        let (a, b) = (r[i - 1], r[i]);
        let f = if b > a {
            ((l - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.t0_k + (i as f64 - 1.0 + f) * self.step_k
    }
}

impl RadianceTable {
    /// The first table index whose radiance is at least `l` (the table's
    /// length if none): `partition_point(|x| x < l)`, started from `l`'s bucket.
    fn first_reaching(&self, l: f64) -> usize {
        let r = &self.radiance;
        let u = (l - r[0]) * self.buckets_per_radiance;
        if u.is_nan() || u < 0.0 {
            // below the table, or NaN
            return r.partition_point(|&x| x < l);
        }
        let b = (u as usize).min(BUCKETS - 1);
        let mut i = self.bucket_start[b] as usize;
        while i < r.len() && r[i] < l {
            i += 1;
        }
        i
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
    fn the_bucketed_search_equals_bisection() {
        let t = RadianceTable::default();
        let r = &t.radiance;
        let (lo, hi) = (r[0], r[r.len() - 1]);
        // table entries themselves, values between them, and beyond both ends
        let probes = r
            .iter()
            .copied()
            .chain((0..20_000).map(|k| lo - 1.0 + (hi - lo + 2.0) * k as f64 / 20_000.0))
            .chain([f64::NAN, -1.0, 1e9]);
        for l in probes {
            assert_eq!(t.first_reaching(l), r.partition_point(|&x| x < l), "{l}");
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
