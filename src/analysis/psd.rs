//! Power spectral density by Welch's method (Hann window, 50 % overlap, each
//! segment's mean removed, one-sided), averaged over the segments of several
//! series sampled at the same rate. Units: signal units squared per Hz.

use serde::Serialize;

/// Segment length of the 10 Hz frame tables: 3.2 s (32 samples), 0.31 Hz
/// bins, enough to resolve the trot's roll (gait frequency, ~2.3 Hz) and
/// pitch (twice it, under the 5 Hz Nyquist limit).
pub const SEGMENT_S: f64 = 3.2;
/// Segment length of the IMU whatever its rate: 2.56 s (512 samples at 200
/// Hz), 0.39 Hz bins, so two IMUs' spectra share their bins up to the lower
/// Nyquist limit.
pub const IMU_SEGMENT_S: f64 = 2.56;

/// The segment length in samples for `seconds` at `rate_hz`: even, at least 4.
pub fn segment_samples(rate_hz: f64, seconds: f64) -> usize {
    (((seconds * rate_hz / 2.0).round() as usize) * 2).max(4)
}

/// Welch's estimate accumulated over series.
#[derive(Clone, Debug, PartialEq)]
pub struct Welch {
    pub rate_hz: f64,
    pub segment: usize,
    sum: Vec<f64>,
    segments: usize,
}

/// The spectrum for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spectrum {
    pub freq_hz: Vec<f64>,
    pub power_per_hz: Vec<f64>,
    pub segments: usize,
    /// Frequency of the largest bin above 0 Hz.
    pub peak_hz: f64,
    /// Integral of the PSD: the variance of the series (units squared).
    pub total_power: f64,
}

fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect()
}

impl Welch {
    pub fn new(rate_hz: f64, segment: usize) -> Welch {
        assert!(segment >= 4 && segment % 2 == 0, "segment {segment}");
        Welch {
            rate_hz,
            segment,
            sum: vec![0.0; segment / 2 + 1],
            segments: 0,
        }
    }

    /// Adds the segments of one series (shorter than a segment: nothing).
    pub fn add(&mut self, x: &[f64]) {
        let n = self.segment;
        let w = hann(n);
        let w2: f64 = w.iter().map(|v| v * v).sum();
        // e^{-2 pi i m / n} for m = k i mod n
        let (cos, sin): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|m| {
                let a = -2.0 * std::f64::consts::PI * m as f64 / n as f64;
                (a.cos(), a.sin())
            })
            .unzip();
        let mut seg = vec![0.0; n];
        let mut start = 0;
        while start + n <= x.len() {
            let mean = x[start..start + n].iter().sum::<f64>() / n as f64;
            for (i, v) in seg.iter_mut().enumerate() {
                *v = (x[start + i] - mean) * w[i];
            }
            for (k, acc) in self.sum.iter_mut().enumerate() {
                let (mut re, mut im) = (0.0, 0.0);
                for (i, v) in seg.iter().enumerate() {
                    let m = (k * i) % n;
                    re += v * cos[m];
                    im += v * sin[m];
                }
                let one_sided = if k == 0 || k == n / 2 { 1.0 } else { 2.0 };
                *acc += one_sided * (re * re + im * im) / (self.rate_hz * w2);
            }
            self.segments += 1;
            start += n / 2;
        }
    }

    /// The averaged spectrum, None before any segment.
    pub fn spectrum(&self) -> Option<Spectrum> {
        if self.segments == 0 {
            return None;
        }
        let df = self.rate_hz / self.segment as f64;
        let p: Vec<f64> = self.sum.iter().map(|s| s / self.segments as f64).collect();
        let peak = (1..p.len())
            .max_by(|&a, &b| p[a].total_cmp(&p[b]))
            .unwrap_or(0);
        Some(Spectrum {
            freq_hz: (0..p.len()).map(|k| k as f64 * df).collect(),
            total_power: p.iter().sum::<f64>() * df,
            peak_hz: peak as f64 * df,
            power_per_hz: p,
            segments: self.segments,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoid_peaks_at_its_frequency_with_its_variance() {
        // amplitude 2 at 2.5 Hz (on a bin), sampled at 10 Hz, plus an offset
        let x: Vec<f64> = (0..400)
            .map(|i| 1.0 + 2.0 * (2.0 * std::f64::consts::PI * 2.5 * i as f64 / 10.0).sin())
            .collect();
        let mut w = Welch::new(10.0, segment_samples(10.0, SEGMENT_S));
        w.add(&x);
        let s = w.spectrum().unwrap();
        assert_eq!(s.freq_hz.len(), 32 / 2 + 1);
        assert_eq!(s.freq_hz[1], 10.0 / 32.0);
        assert_eq!(s.peak_hz, 2.5);
        assert_eq!(s.segments, (400 - 32) / 16 + 1);
        // Parseval: the variance A^2 / 2 = 2 (the offset is removed)
        assert!((s.total_power - 2.0).abs() < 0.02, "{}", s.total_power);
        // a second series of the same signal does not change the average
        w.add(&x);
        let t = w.spectrum().unwrap();
        assert!((t.total_power - s.total_power).abs() < 1e-9);
    }

    #[test]
    fn short_series_give_no_spectrum() {
        let mut w = Welch::new(10.0, segment_samples(10.0, SEGMENT_S));
        w.add(&[1.0; 31]);
        assert_eq!(w.spectrum(), None);
    }
}
