//! The domain figures of one or more datasets as chart panels (overlaid
//! when several): `kennel stats` draws one dataset, `kennel compare` two.

use super::domain::DomainStats;
use super::histogram::Histogram;
use super::psd::Spectrum;
use crate::report::chart::{render, Panel, Series, Style};
use anyhow::Result;
use std::path::Path;

fn steps(name: &str, k: usize, h: &Histogram) -> Option<Series> {
    (h.counts.iter().sum::<u64>() > 0)
        .then(|| Series::new(name, k, Style::Steps, h.density_points()))
}

fn spectrum(name: &str, k: usize, s: &Option<Spectrum>) -> Option<Series> {
    s.as_ref().map(|s| {
        Series::line(
            name,
            k,
            s.freq_hz
                .iter()
                .copied()
                .zip(s.power_per_hz.iter().copied())
                .skip(1)
                .collect(),
        )
    })
}

/// Draws the domain panels of `sets` (name, stats) into one PNG.
pub fn domain_chart(title: &str, sets: &[(&str, &DomainStats)], png: &Path) -> Result<()> {
    let panel = |title: &str, x: &str, y: &str, log_y: bool, series: Vec<Series>| Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series,
        log_y,
    };
    let hist = |f: &dyn Fn(&DomainStats) -> &Histogram| -> Vec<Series> {
        sets.iter()
            .enumerate()
            .filter_map(|(k, (n, s))| steps(n, k, f(s)))
            .collect()
    };
    let spectra = |f: &dyn Fn(&DomainStats) -> &Option<Spectrum>| -> Vec<Series> {
        sets.iter()
            .enumerate()
            .filter_map(|(k, (n, s))| spectrum(n, k, f(s)))
            .collect()
    };
    let panels = vec![
        panel(
            "class mix of occupied voxels",
            "class id 1..12 (dataset.json classes)",
            "fraction",
            false,
            sets.iter()
                .enumerate()
                .map(|(k, (n, s))| {
                    Series::line(
                        n,
                        k,
                        s.classes
                            .fraction_of_occupied
                            .iter()
                            .enumerate()
                            .skip(1)
                            .map(|(id, &f)| (id as f64, f))
                            .collect(),
                    )
                })
                .collect(),
        ),
        panel(
            "occupancy density vs distance",
            "horizontal distance from the LiDAR (m)",
            "occupied fraction",
            false,
            sets.iter()
                .enumerate()
                .map(|(k, (n, s))| {
                    let o = &s.occupancy_vs_distance;
                    Series::line(
                        n,
                        k,
                        o.edges_m
                            .iter()
                            .zip(&o.occupied_fraction)
                            .map(|(e, f)| (e + 0.5, *f))
                            .collect(),
                    )
                })
                .collect(),
        ),
        panel(
            "LiDAR range",
            "range (m)",
            "density per m",
            false,
            hist(&|s| &s.lidar.range_m),
        ),
        panel(
            "LiDAR elevation (scan pattern)",
            "elevation (deg, LiDAR frame)",
            "density per deg",
            false,
            hist(&|s| &s.lidar.elevation_deg),
        ),
        panel(
            "LiDAR intensity",
            "intensity 0..255",
            "density",
            false,
            hist(&|s| &s.lidar.intensity),
        ),
        panel(
            "ERP strip luma",
            "luma 0..255",
            "density",
            false,
            hist(&|s| &s.images.erp_luma),
        ),
        panel(
            "thermal brightness temperature",
            "K",
            "density per K",
            false,
            hist(&|s| &s.images.thermal_k),
        ),
        panel(
            "thermal AGC image",
            "8-bit value",
            "density",
            false,
            hist(&|s| &s.images.thermal_agc),
        ),
        panel(
            "polarization DoLP",
            "DoLP",
            "density",
            false,
            hist(&|s| &s.images.dolp),
        ),
        panel(
            "roll PSD, attitude (poses.csv)",
            "Hz",
            "deg^2/Hz",
            true,
            spectra(&|s| &s.jitter.attitude_roll_deg),
        ),
        panel(
            "pitch PSD, attitude (poses.csv)",
            "Hz",
            "deg^2/Hz",
            true,
            spectra(&|s| &s.jitter.attitude_pitch_deg),
        ),
        panel(
            "roll PSD, jitter (jitter.csv)",
            "Hz",
            "deg^2/Hz",
            true,
            spectra(&|s| &s.jitter.jitter_roll_deg),
        ),
        panel(
            "pitch PSD, jitter (jitter.csv)",
            "Hz",
            "deg^2/Hz",
            true,
            spectra(&|s| &s.jitter.jitter_pitch_deg),
        ),
        panel(
            "roll-rate PSD (imu.csv gyro_x)",
            "Hz",
            "(rad/s)^2/Hz",
            true,
            spectra(&|s| &s.jitter.gyro_roll_rate),
        ),
        panel(
            "pitch-rate PSD (imu.csv gyro_y)",
            "Hz",
            "(rad/s)^2/Hz",
            true,
            spectra(&|s| &s.jitter.gyro_pitch_rate),
        ),
    ];
    render(title, &panels, 2, png)
}
