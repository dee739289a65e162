//! The figures that describe a dataset's domain, for `kennel stats` and
//! `kennel compare`: class voxel distribution, LiDAR points per frame and
//! range and intensity histograms, image intensity histograms per modality
//! (ERP luma, thermal brightness temperature and AGC, DoLP), the body's roll
//! and pitch spectra, and occupancy density against distance. Only the
//! contract's files are read (docs/FORMAT.md), so the real PanoMMOcc data can
//! be described the same way; a modality whose files are absent is left out.

use super::histogram::Histogram;
use super::psd::{segment_samples, Spectrum, Welch, IMU_SEGMENT_S, SEGMENT_S};
use crate::dataset::csv_table::CsvTable;
use crate::dataset::layout::frame_file;
use crate::dataset::stokes::{cell_stokes, dolp};
use crate::train::dataset::{read_lidar, read_occ, Dataset, FrameRef, SequenceEntry};
use anyhow::{Context, Result};
use kennel_model::grid::{GRID_XY, GRID_Z, VOXEL_M};
use kennel_scenes::class::{Class, NUM_LABELS};
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Radial bins of the occupancy density: 1 m from the LiDAR origin out to the
/// grid corners (17.8 m).
pub const RING_M: f64 = 1.0;
pub const RINGS: usize = 18;
/// The contract's frame rate (poses.csv, jitter.csv: one row per frame).
const FRAME_RATE_HZ: f64 = 10.0;
/// Darkest 2x2 polarization cell with a DoLP (S0 in summed 8-bit counts).
const MIN_S0: f32 = 8.0;

/// Summary of a per-frame count.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CountSummary {
    pub mean: f64,
    pub std: f64,
    pub min: u64,
    pub max: u64,
}

impl CountSummary {
    fn of(v: &[u64]) -> CountSummary {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<u64>() as f64 / n;
        let var = v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
        CountSummary {
            mean,
            std: var.sqrt(),
            min: v.iter().copied().min().unwrap_or(0),
            max: v.iter().copied().max().unwrap_or(0),
        }
    }
}

/// Voxel classes over the used frames (id 0 = free, 1..12 by name).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Classes {
    pub frames: usize,
    /// Voxels per label id 0..12.
    pub voxels: Vec<u64>,
    pub names: Vec<String>,
    /// Fraction of the occupied voxels per label id 0..12, aligned with
    /// `voxels` and `names` (free, id 0, is none of them: 0).
    pub fraction_of_occupied: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Lidar {
    pub frames: usize,
    /// None without LiDAR files.
    pub points_per_frame: Option<CountSummary>,
    pub range_m: Histogram,
    /// Elevation of the points in the LiDAR frame, 1-degree bins over -10 .. 55
    /// (the MID-360's field is -7 .. +52): the scan pattern's density.
    pub elevation_deg: Histogram,
    pub intensity: Histogram,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Images {
    /// Frames with an ERP strip, a thermal image, a polarization image.
    pub erp_frames: usize,
    pub thermal_frames: usize,
    pub polar_frames: usize,
    /// ERP strip luma (BT.601), 8-bit.
    pub erp_luma: Histogram,
    /// Thermal brightness temperature (K) from thermal_raw (centi-kelvin).
    pub thermal_k: Histogram,
    /// The 8-bit AGC image.
    pub thermal_agc: Histogram,
    /// DoLP per 2x2 Bayer cell (cells with S0 above a dark threshold).
    pub dolp: Histogram,
}

/// Roll and pitch spectra (Welch PSD, see psd.rs); None where no sequence
/// has a segment's worth of samples or the file is absent.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Jitter {
    /// poses.csv roll_deg, pitch_deg at the frame rate (deg^2/Hz): the
    /// attitude, with the terrain's slopes (what any dataset's poses give).
    pub attitude_roll_deg: Option<Spectrum>,
    pub attitude_pitch_deg: Option<Spectrum>,
    /// jitter.csv d_roll_deg, d_pitch_deg (actual minus nominal; known only
    /// for synthetic data).
    pub jitter_roll_deg: Option<Spectrum>,
    pub jitter_pitch_deg: Option<Spectrum>,
    /// imu.csv gyro_x, gyro_y ((rad/s)^2/Hz) at the IMU's rate: roll and
    /// pitch rate, where the gait shows.
    pub gyro_roll_rate: Option<Spectrum>,
    pub gyro_pitch_rate: Option<Spectrum>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OccupancyByDistance {
    /// Lower edges of the horizontal-distance rings from the grid centre (m).
    pub edges_m: Vec<f64>,
    /// Occupied voxels / voxels in the ring, over the used frames; empty
    /// without label files.
    pub occupied_fraction: Vec<f64>,
}

/// Everything `kennel stats` reports about a dataset's domain.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DomainStats {
    pub dataset: String,
    pub sequences: usize,
    pub frame_stride: u32,
    pub classes: Classes,
    pub lidar: Lidar,
    pub images: Images,
    pub jitter: Jitter,
    pub occupancy_vs_distance: OccupancyByDistance,
    /// What the dataset has no files of, so its figures are empty or null:
    /// any of labels, lidar, erp, thermal, polar, and the spectra of
    /// poses.csv, jitter.csv, imu.csv (absent, or shorter than a segment).
    pub left_out: Vec<String>,
}

/// One frame's contribution.
#[derive(Clone, Debug)]
struct Part {
    classes: Option<[u64; NUM_LABELS]>,
    ring_occupied: [u64; RINGS],
    points: Option<u64>,
    range: Histogram,
    elevation: Histogram,
    intensity: Histogram,
    erp: Option<Histogram>,
    thermal_k: Option<Histogram>,
    agc: Option<Histogram>,
    dolp: Option<Histogram>,
}

fn empty_part() -> Part {
    Part {
        classes: None,
        ring_occupied: [0; RINGS],
        points: None,
        range: Histogram::new(0.0, 80.0, 80),
        elevation: Histogram::new(-10.0, 55.0, 65),
        intensity: Histogram::new(0.0, 256.0, 64),
        erp: None,
        thermal_k: None,
        agc: None,
        dolp: None,
    }
}

/// The ring of each (x, y) column of the grid (voxel centres, LiDAR at the centre).
fn ring_of_column() -> Vec<usize> {
    let c = GRID_XY as f64 / 2.0;
    (0..GRID_XY * GRID_XY)
        .map(|i| {
            let (x, y) = (
                (i / GRID_XY) as f64 + 0.5 - c,
                (i % GRID_XY) as f64 + 0.5 - c,
            );
            let r = (x * x + y * y).sqrt() * VOXEL_M as f64;
            ((r / RING_M) as usize).min(RINGS - 1)
        })
        .collect()
}

fn image_at(path: &Path) -> Result<Option<image::DynamicImage>> {
    if !path.exists() {
        return Ok(None);
    }
    image::open(path)
        .map(Some)
        .with_context(|| format!("cannot read {}", path.display()))
}

fn frame_part(root: &Path, pal_ext: &str, at: &FrameRef, rings: &[usize]) -> Result<Part> {
    let f = |dir: &str, ext: &str| root.join(frame_file(&at.sequence, dir, at.frame, ext));
    let mut p = empty_part();
    let occ = f("occ", "npy");
    if occ.exists() {
        let labels = read_occ(&occ)?;
        let mut c = [0u64; NUM_LABELS];
        for (i, &l) in labels.iter().enumerate() {
            if l != 255 {
                c[(l as usize).min(NUM_LABELS - 1)] += 1;
                if l != 0 {
                    p.ring_occupied[rings[i / GRID_Z]] += 1;
                }
            }
        }
        p.classes = Some(c);
    }
    let lidar = f("lidar", "bin");
    if lidar.exists() {
        let pts = read_lidar(&lidar)?;
        p.points = Some(pts.len() as u64);
        for q in &pts {
            let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            p.range.add(r as f64);
            let horizontal = (q[0] * q[0] + q[1] * q[1]).sqrt();
            p.elevation
                .add((q[2] as f64).atan2(horizontal as f64).to_degrees());
            p.intensity.add(q[3] as f64);
        }
    }
    if let Some(im) = image_at(&f("pal_erp", pal_ext))? {
        let mut h = Histogram::new(0.0, 256.0, 64);
        for px in im.to_rgb8().pixels() {
            let [r, g, b] = px.0.map(|v| v as f64);
            h.add(0.299 * r + 0.587 * g + 0.114 * b);
        }
        p.erp = Some(h);
    }
    if let Some(im) = image_at(&f("thermal_raw", "png"))? {
        let mut h = Histogram::new(230.0, 350.0, 120);
        for px in im.to_luma16().pixels() {
            h.add(px.0[0] as f64 / 100.0);
        }
        p.thermal_k = Some(h);
    }
    if let Some(im) = image_at(&f("thermal", "png"))? {
        let mut h = Histogram::new(0.0, 256.0, 64);
        for px in im.to_luma8().pixels() {
            h.add(px.0[0] as f64);
        }
        p.agc = Some(h);
    }
    if let Some(im) = image_at(&f("polar", "png"))? {
        let im = im.to_rgba8();
        let mut h = Histogram::new(0.0, 1.0, 50);
        for y in 0..im.height() / 2 {
            for x in 0..im.width() / 2 {
                if let Some(d) = dolp(cell_stokes(&im, x, y), MIN_S0) {
                    h.add(d as f64);
                }
            }
        }
        p.dolp = Some(h);
    }
    Ok(p)
}

fn merge_opt(acc: &mut Histogram, part: &Option<Histogram>, frames: &mut usize) {
    if let Some(h) = part {
        acc.merge(h);
        *frames += 1;
    }
}

/// Welch spectra of two columns of every sequence's `file`, sampled at
/// `rate_hz` (None: from the t_s column's median step).
fn column_spectra(
    dir: &Path,
    sequences: &[SequenceEntry],
    file: &str,
    columns: [&str; 2],
    rate_hz: Option<f64>,
    segment_s: f64,
) -> Result<[Option<Spectrum>; 2]> {
    let mut acc: Option<[Welch; 2]> = None;
    for s in sequences {
        let p = dir.join(format!("sequences/{}/{file}", s.name));
        if !p.exists() {
            continue;
        }
        let t = CsvTable::read(&p)?;
        let (Some(a), Some(b)) = (t.column(columns[0]), t.column(columns[1])) else {
            continue;
        };
        let rate = match rate_hz {
            Some(r) => r,
            None => {
                let ts = t
                    .column("t_s")
                    .with_context(|| format!("{}: no t_s column", p.display()))?;
                let mut d: Vec<f64> = ts.windows(2).map(|w| w[1] - w[0]).collect();
                d.sort_by(f64::total_cmp);
                match d.get(d.len() / 2) {
                    Some(&step) if step > 0.0 => 1.0 / step,
                    _ => continue,
                }
            }
        };
        let segment = segment_samples(rate, segment_s);
        let w = acc.get_or_insert_with(|| [Welch::new(rate, segment), Welch::new(rate, segment)]);
        // one rate within 1 %: a real recording's clock jitters (200 Hz with
        // 20 us of jitter, stored in ns, gives medians 1e-4 apart), and its
        // spectrum is taken at the first sequence's rate
        if (w[0].rate_hz - rate).abs() > 0.01 * rate {
            anyhow::bail!(
                "{}: sampled at {rate} Hz, the other sequences at {} Hz",
                p.display(),
                w[0].rate_hz
            );
        }
        w[0].add(&a);
        w[1].add(&b);
    }
    Ok(match acc {
        Some([a, b]) => [a.spectrum(), b.spectrum()],
        None => [None, None],
    })
}

fn spectra(dir: &Path, sequences: &[SequenceEntry]) -> Result<Jitter> {
    let [attitude_roll_deg, attitude_pitch_deg] = column_spectra(
        dir,
        sequences,
        "poses.csv",
        ["roll_deg", "pitch_deg"],
        Some(FRAME_RATE_HZ),
        SEGMENT_S,
    )?;
    let [jitter_roll_deg, jitter_pitch_deg] = column_spectra(
        dir,
        sequences,
        "jitter.csv",
        ["d_roll_deg", "d_pitch_deg"],
        Some(FRAME_RATE_HZ),
        SEGMENT_S,
    )?;
    let [gyro_roll_rate, gyro_pitch_rate] = column_spectra(
        dir,
        sequences,
        "imu.csv",
        ["gyro_x", "gyro_y"],
        None,
        IMU_SEGMENT_S,
    )?;
    Ok(Jitter {
        attitude_roll_deg,
        attitude_pitch_deg,
        jitter_roll_deg,
        jitter_pitch_deg,
        gyro_roll_rate,
        gyro_pitch_rate,
    })
}

/// Computes the statistics of the dataset at `dir` over every `frame_stride`-th frame.
pub fn domain_stats(dir: &Path, frame_stride: u32) -> Result<DomainStats> {
    anyhow::ensure!(frame_stride >= 1, "--frame-stride must be at least 1");
    let ds = Dataset::open(dir)?;
    let frames: Vec<FrameRef> = ds
        .frames("all")
        .into_iter()
        .filter(|f| f.frame % frame_stride == 0)
        .collect();
    let rings = ring_of_column();
    let parts: Vec<Part> = frames
        .par_iter()
        .map(|at| frame_part(dir, &ds.pal_ext, at, &rings))
        .collect::<Result<_>>()?;
    let mut classes = [0u64; NUM_LABELS];
    let mut class_frames = 0;
    let mut ring_occ = [0u64; RINGS];
    let mut points = Vec::new();
    let mut acc = empty_part();
    let mut erp = Histogram::new(0.0, 256.0, 64);
    let mut thermal_k = Histogram::new(230.0, 350.0, 120);
    let mut agc = Histogram::new(0.0, 256.0, 64);
    let mut dolp_h = Histogram::new(0.0, 1.0, 50);
    let (mut erp_frames, mut thermal_frames, mut agc_frames, mut polar_frames) = (0, 0, 0, 0);
    for p in &parts {
        if let Some(c) = p.classes {
            for (a, b) in classes.iter_mut().zip(c) {
                *a += b;
            }
            class_frames += 1;
            for (a, b) in ring_occ.iter_mut().zip(p.ring_occupied) {
                *a += b;
            }
        }
        if let Some(n) = p.points {
            points.push(n);
            acc.range.merge(&p.range);
            acc.elevation.merge(&p.elevation);
            acc.intensity.merge(&p.intensity);
        }
        merge_opt(&mut erp, &p.erp, &mut erp_frames);
        merge_opt(&mut thermal_k, &p.thermal_k, &mut thermal_frames);
        merge_opt(&mut agc, &p.agc, &mut agc_frames);
        merge_opt(&mut dolp_h, &p.dolp, &mut polar_frames);
    }
    let occupied: u64 = classes[1..].iter().sum();
    let mut ring_voxels = [0u64; RINGS];
    for &r in &rings {
        ring_voxels[r] += (GRID_Z * class_frames) as u64;
    }
    let jitter = spectra(dir, &ds.sequences)?;
    let left_out = [
        ("labels", class_frames == 0),
        ("lidar", points.is_empty()),
        ("erp", erp_frames == 0),
        ("thermal", thermal_frames.max(agc_frames) == 0),
        ("polar", polar_frames == 0),
        // a spectrum needs its file and one segment's samples (3.2 s, 2.56 s)
        ("poses.csv spectra", jitter.attitude_roll_deg.is_none()),
        ("jitter.csv spectra", jitter.jitter_roll_deg.is_none()),
        ("imu.csv spectra", jitter.gyro_roll_rate.is_none()),
    ]
    .iter()
    .filter(|(_, absent)| *absent)
    .map(|(what, _)| what.to_string())
    .collect();
    Ok(DomainStats {
        dataset: dir.display().to_string(),
        sequences: ds.sequences.len(),
        frame_stride,
        classes: Classes {
            frames: class_frames,
            voxels: classes.to_vec(),
            names: std::iter::once("free".to_string())
                .chain(Class::ALL.iter().map(|c| c.name().to_string()))
                .collect(),
            fraction_of_occupied: std::iter::once(0.0)
                .chain(
                    classes[1..]
                        .iter()
                        .map(|&c| c as f64 / occupied.max(1) as f64),
                )
                .collect(),
        },
        lidar: Lidar {
            frames: points.len(),
            points_per_frame: (!points.is_empty()).then(|| CountSummary::of(&points)),
            range_m: acc.range,
            elevation_deg: acc.elevation,
            intensity: acc.intensity,
        },
        images: Images {
            erp_frames,
            thermal_frames: thermal_frames.max(agc_frames),
            polar_frames,
            erp_luma: erp,
            thermal_k,
            thermal_agc: agc,
            dolp: dolp_h,
        },
        jitter,
        left_out,
        occupancy_vs_distance: OccupancyByDistance {
            edges_m: (0..RINGS).map(|i| i as f64 * RING_M).collect(),
            occupied_fraction: if class_frames == 0 {
                Vec::new()
            } else {
                ring_occ
                    .iter()
                    .zip(ring_voxels)
                    .map(|(&o, v)| o as f64 / v.max(1) as f64)
                    .collect()
            },
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_cover_the_grid_from_the_centre_out() {
        let r = ring_of_column();
        // the four centre columns are 0.28 m out, the corner ones 17.8 m
        let c = GRID_XY / 2;
        for (x, y) in [(c - 1, c - 1), (c, c), (c - 1, c)] {
            assert_eq!(r[x * GRID_XY + y], 0);
        }
        assert_eq!(r[0], 17);
        // a column 10 voxels out along x: (10 - 0.5) x 0.4 = 3.8 m
        assert_eq!(r[(c + 9) * GRID_XY + c], 3);
        let mut per_ring = [0; RINGS];
        for &k in &r {
            per_ring[k] += 1;
        }
        // ring 0 (radius 1 m = 2.5 voxels): centres at (0.5, 0.5), (0.5, 1.5), (1.5, 1.5) voxels, 4 + 8 + 4
        assert_eq!(per_ring[0], 16);
        assert_eq!(per_ring.iter().sum::<usize>(), GRID_XY * GRID_XY);
    }

    #[test]
    fn count_summary_of_known_values() {
        let s = CountSummary::of(&[2, 4, 4, 4, 5, 5, 7, 9]);
        assert_eq!((s.mean, s.std, s.min, s.max), (5.0, 2.0, 2, 9));
    }
}
