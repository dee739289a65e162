//! The domain gap between two datasets' statistics: distances between their
//! distributions (Jensen-Shannon in bits and total variation, both 0 for
//! the same distribution), ratios of their scalars (1 for the same).

use super::domain::DomainStats;
use super::histogram::{jensen_shannon, normalised, total_variation, Histogram};
use super::psd::Spectrum;
use serde_json::{json, Value};

fn distances(p: &[f64], q: &[f64]) -> Value {
    json!({"js_bits": jensen_shannon(p, q), "tv": total_variation(p, q)})
}

fn histogram_gap(a: &Histogram, b: &Histogram) -> Value {
    if a.total() == 0 || b.total() == 0 {
        return Value::Null;
    }
    let mut v = distances(&a.probabilities(), &b.probabilities());
    v["mean_a"] = json!(a.mean());
    v["mean_b"] = json!(b.mean());
    v
}

fn ratio(a: f64, b: f64) -> Option<f64> {
    (a != 0.0).then(|| b / a)
}

fn spectrum_gap(a: &Option<Spectrum>, b: &Option<Spectrum>) -> Value {
    let (Some(a), Some(b)) = (a, b) else {
        return Value::Null;
    };
    // over the band both see (up to the lower Nyquist limit), B's density
    // read at A's bins (linearly between B's; exact where the spacings
    // agree, as kennel's 2.56 s segments make them at 200 and 400 Hz; a
    // real IMU at 199.5 Hz lands a little off)
    let df = |s: &Spectrum| s.freq_hz.get(1).copied().unwrap_or(0.0);
    let (dfa, dfb) = (df(a), df(b));
    if dfa <= 0.0 || dfb <= 0.0 {
        return Value::Null;
    }
    let b_max = b.freq_hz.last().copied().unwrap_or(0.0);
    let n = a
        .freq_hz
        .iter()
        .take_while(|&&f| f <= b_max * (1.0 + 1e-9))
        .count();
    if n < 2 {
        return Value::Null;
    }
    let last = b.power_per_hz.len() - 1;
    let b_at = |f: f64| {
        let x = (f / dfb).min(last as f64);
        let k = (x.floor() as usize).min(last);
        let w = x - k as f64;
        b.power_per_hz[k] * (1.0 - w) + b.power_per_hz[(k + 1).min(last)] * w
    };
    let pa = &a.power_per_hz[..n];
    let pb: Vec<f64> = a.freq_hz[..n].iter().map(|&f| b_at(f)).collect();
    let (band_a, band_b) = (pa.iter().sum::<f64>() * dfa, pb.iter().sum::<f64>() * dfa);
    match (normalised(pa), normalised(&pb)) {
        (Some(p), Some(q)) => {
            let mut v = distances(&p, &q);
            v["band_hz"] = json!([0.0, a.freq_hz[n - 1]]);
            v["power_ratio_b_over_a"] = json!(ratio(band_a, band_b));
            v["peak_hz_a"] = json!(a.peak_hz);
            v["peak_hz_b"] = json!(b.peak_hz);
            v
        }
        _ => Value::Null,
    }
}

/// The gap report: one entry per figure, plus the largest JS divergence.
pub fn gap(a: &DomainStats, b: &DomainStats) -> Value {
    let classes = match (
        normalised(a.classes.fraction_of_occupied.get(1..).unwrap_or_default()),
        normalised(b.classes.fraction_of_occupied.get(1..).unwrap_or_default()),
    ) {
        (Some(p), Some(q)) => {
            let occ = |s: &DomainStats| {
                let t: u64 = s.classes.voxels.iter().sum();
                s.classes.voxels[1..].iter().sum::<u64>() as f64 / t.max(1) as f64
            };
            let mut v = distances(&p, &q);
            v["occupied_fraction_a"] = json!(occ(a));
            v["occupied_fraction_b"] = json!(occ(b));
            v
        }
        _ => Value::Null,
    };
    // a figure one dataset lacks the files for is null, not a gap to zeros
    let points = match (&a.lidar.points_per_frame, &b.lidar.points_per_frame) {
        (Some(pa), Some(pb)) => {
            json!({"mean_a": pa.mean, "mean_b": pb.mean, "ratio_b_over_a": ratio(pa.mean, pb.mean)})
        }
        _ => Value::Null,
    };
    let da = &a.occupancy_vs_distance.occupied_fraction;
    let db = &b.occupancy_vs_distance.occupied_fraction;
    let occupancy = if da.is_empty() || db.is_empty() {
        Value::Null
    } else {
        json!({
            "mean_abs_difference": da.iter().zip(db).map(|(x, y)| (x - y).abs()).sum::<f64>() / da.len() as f64
        })
    };
    let mut v = json!({
        "classes": classes,
        "lidar_points_per_frame": points,
        "lidar_range_m": histogram_gap(&a.lidar.range_m, &b.lidar.range_m),
        "lidar_elevation_deg": histogram_gap(&a.lidar.elevation_deg, &b.lidar.elevation_deg),
        "lidar_intensity": histogram_gap(&a.lidar.intensity, &b.lidar.intensity),
        "erp_luma": histogram_gap(&a.images.erp_luma, &b.images.erp_luma),
        "thermal_k": histogram_gap(&a.images.thermal_k, &b.images.thermal_k),
        "thermal_agc": histogram_gap(&a.images.thermal_agc, &b.images.thermal_agc),
        "dolp": histogram_gap(&a.images.dolp, &b.images.dolp),
        "attitude_roll_psd": spectrum_gap(&a.jitter.attitude_roll_deg, &b.jitter.attitude_roll_deg),
        "attitude_pitch_psd": spectrum_gap(&a.jitter.attitude_pitch_deg, &b.jitter.attitude_pitch_deg),
        "jitter_roll_psd": spectrum_gap(&a.jitter.jitter_roll_deg, &b.jitter.jitter_roll_deg),
        "jitter_pitch_psd": spectrum_gap(&a.jitter.jitter_pitch_deg, &b.jitter.jitter_pitch_deg),
        "gyro_roll_rate_psd": spectrum_gap(&a.jitter.gyro_roll_rate, &b.jitter.gyro_roll_rate),
        "gyro_pitch_rate_psd": spectrum_gap(&a.jitter.gyro_pitch_rate, &b.jitter.gyro_pitch_rate),
        "occupancy_vs_distance": occupancy,
    });
    let max_js = v
        .as_object()
        .expect("object")
        .values()
        .filter_map(|e| e["js_bits"].as_f64())
        .fold(0.0, f64::max);
    v["max_js_bits"] = json!(max_js);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::psd::{segment_samples, Welch, IMU_SEGMENT_S};

    fn imu_spectrum(rate_hz: f64) -> Spectrum {
        // 40 s of a 2.34375 Hz gait sinusoid (on a bin of 1 / 2.56 s) plus a
        // slower one: the same signal at any rate
        let x: Vec<f64> = (0..(40.0 * rate_hz) as usize)
            .map(|i| {
                let t = i as f64 / rate_hz;
                (std::f64::consts::TAU * 2.34375 * t).sin()
                    + 0.3 * (std::f64::consts::TAU * 0.78125 * t).cos()
            })
            .collect();
        let mut w = Welch::new(rate_hz, segment_samples(rate_hz, IMU_SEGMENT_S));
        w.add(&x);
        w.spectrum().unwrap()
    }

    #[test]
    fn imus_at_other_rates_compare_over_their_common_band() {
        let (a, b) = (imu_spectrum(200.0), imu_spectrum(400.0));
        assert_eq!((a.peak_hz, b.peak_hz), (2.34375, 2.34375));
        let v = spectrum_gap(&Some(a.clone()), &Some(b));
        assert!(v["js_bits"].as_f64().unwrap() < 1e-6, "{v}");
        assert_eq!(v["band_hz"], json!([0.0, 100.0]));
        assert!(
            (v["power_ratio_b_over_a"].as_f64().unwrap() - 1.0).abs() < 1e-6,
            "{v}"
        );
        // an IMU at 199.5 Hz (bins 0.2 % apart from A's): still compared, and close
        let c = imu_spectrum(199.5);
        let v = spectrum_gap(&Some(a.clone()), &Some(c));
        assert!(v["js_bits"].as_f64().unwrap() < 0.05, "{v}");
        // a spectrum without bins is not compared
        let mut empty = a.clone();
        empty.freq_hz.truncate(1);
        empty.power_per_hz.truncate(1);
        assert!(spectrum_gap(&Some(a), &Some(empty)).is_null());
    }
}
