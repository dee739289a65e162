//! `kennel preview`: one contact sheet of a frame: PAL raw, ERP strip, thermal,
//! polarization (S0, DoLP, AoLP), LiDAR and occupancy bird's-eye views with
//! the class legend, and the sequence's jitter trace (its attitude without
//! jitter.csv). Real data works too: a panel whose file is absent says so.

use super::csv_table::CsvTable;
use super::draw::{draw_label, draw_text, fill_rect};
use super::layout::frame_file;
use super::stokes::{aolp, cell_stokes, dolp};
use crate::train::dataset::Dataset;
use anyhow::{bail, Context, Result};
use image::{imageops, Rgb, RgbImage};
use kennel_render::shading::tone_curve;
use kennel_scenes::class::{label_color_rgb, Class};
use std::path::Path;

const W: u32 = 2048;
const TEXT: Rgb<u8> = Rgb([235, 235, 235]);

fn paste(canvas: &mut RgbImage, tile: &RgbImage, x: u32, y: u32, w: u32, h: u32, title: &str) {
    let scaled = imageops::resize(tile, w, h, imageops::FilterType::Triangle);
    imageops::replace(canvas, &scaled, x as i64, y as i64);
    draw_label(canvas, x + 3, y + 3, title, TEXT, 2);
}

fn load_rgb(path: &Path) -> Result<RgbImage> {
    Ok(image::open(path)
        .with_context(|| format!("cannot read {}", path.display()))?
        .into_rgb8())
}

/// A 2 x 2 cell's largest S0: four pixels at 255 under each of the four angles, halved.
const MAX_CELL_S0: f32 = 2040.0;

/// S0, DoLP and AoLP images (half size) from the PolarizedAngles RGBA mosaic.
fn polar_tiles(path: &Path) -> Result<[RgbImage; 3]> {
    let im = image::open(path)
        .with_context(|| format!("cannot read {}", path.display()))?
        .into_rgba8();
    Ok(polar_tiles_of(&im))
}

/// [`polar_tiles`] of a decoded mosaic. S0 is linear in the raw data, so a
/// night frame's is nearly black at a linear scale; the tile shows it with
/// the display gamma 2.2 over 0 .. 2040 (a cell's largest S0): the PAL's
/// tone curve.
fn polar_tiles_of(im: &image::RgbaImage) -> [RgbImage; 3] {
    let (w, h) = (im.width() / 2, im.height() / 2);
    let mut out = [
        RgbImage::new(w, h),
        RgbImage::new(w, h),
        RgbImage::new(w, h),
    ];
    for y in 0..h {
        for x in 0..w {
            let s = cell_stokes(im, x, y);
            let dolp = dolp(s, 1.0).unwrap_or(0.0);
            let aolp = aolp(s); // -pi/2 .. pi/2
            let g = tone_curve(s[0] / MAX_CELL_S0).round() as u8;
            out[0].put_pixel(x, y, Rgb([g, g, g]));
            // linear over 0 .. 1, as polarization viewers show it: a day
            // scene's median is about 0.25 and its sky 0.5-0.7, which a
            // stronger gain turned white
            let d = (dolp * 255.0).clamp(0.0, 255.0) as u8;
            out[1].put_pixel(x, y, Rgb([d, d, d]));
            let hue = (aolp / std::f32::consts::PI + 0.5) * 6.0;
            let v = (dolp * 8.0).clamp(0.15, 1.0) * 255.0;
            let c = |k: f32| ((((hue + k) % 6.0) - 3.0).abs() - 1.0).clamp(0.0, 1.0) * v;
            out[2].put_pixel(x, y, Rgb([c(0.0) as u8, c(4.0) as u8, c(2.0) as u8]));
        }
    }
    out
}

fn lidar_bev(path: &Path, size: u32) -> Result<RgbImage> {
    let data = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut img = RgbImage::from_pixel(size, size, Rgb([10, 10, 14]));
    let m_per_px = 51.2 / size as f32;
    for row in data.chunks_exact(20) {
        let f = |i: usize| {
            f32::from_le_bytes([row[i * 4], row[i * 4 + 1], row[i * 4 + 2], row[i * 4 + 3]])
        };
        let (x, y, z) = (f(0), f(1), f(2));
        let (px, py) = (
            (size as f32 / 2.0 - y / m_per_px) as i64,
            (size as f32 / 2.0 - x / m_per_px) as i64,
        );
        if px >= 0 && py >= 0 && (px as u32) < size && (py as u32) < size {
            let t = ((z + 2.0) / 6.0).clamp(0.0, 1.0);
            img.put_pixel(
                px as u32,
                py as u32,
                Rgb([
                    (255.0 * t) as u8,
                    (255.0 * (1.0 - (2.0 * t - 1.0).abs())) as u8,
                    (255.0 * (1.0 - t)) as u8,
                ]),
            );
        }
    }
    Ok(img)
}

fn occupancy_bev(path: &Path, cell_px: u32) -> Result<RgbImage> {
    let labels = super::stats::read_npz_u8(path, "semantics")?;
    let mut img = RgbImage::from_pixel(64 * cell_px, 64 * cell_px, Rgb([0, 0, 0]));
    for xi in 0..64usize {
        for yi in 0..64usize {
            let top = (0..16)
                .rev()
                .map(|zi| labels[(xi * 64 + yi) * 16 + zi])
                .find(|&l| l != 0 && l != 255);
            if let Some(l) = top {
                let c = Rgb(label_color_rgb(l));
                for dy in 0..cell_px {
                    for dx in 0..cell_px {
                        img.put_pixel(
                            (63 - yi as u32) * cell_px + dx,
                            (63 - xi as u32) * cell_px + dy,
                            c,
                        );
                    }
                }
            }
        }
    }
    Ok(img)
}

/// The sequence's roll and pitch per frame with the shown frame marked: the
/// jitter (jitter.csv, synthetic data) or, without it, the attitude
/// (poses.csv, what any dataset has).
fn motion_plot(seq_dir: &Path, frame: u32, w: u32, h: u32) -> Result<RgbImage> {
    let (path, cols, what) = if seq_dir.join("jitter.csv").is_file() {
        (
            seq_dir.join("jitter.csv"),
            ["d_roll_deg", "d_pitch_deg"],
            "jitter",
        )
    } else {
        (
            seq_dir.join("poses.csv"),
            ["roll_deg", "pitch_deg"],
            "attitude (no jitter.csv)",
        )
    };
    let table = CsvTable::read(&path)?;
    let rows = &table.rows;
    let col = |name: &str| {
        table
            .header
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column {name}", path.display()))
    };
    let (roll, pitch) = (col(cols[0])?, col(cols[1])?);
    // the attitude plotted about its mean (a slope's tilt would hide the gait)
    let mean = |c: usize| rows.iter().map(|r| r[c]).sum::<f64>() / rows.len().max(1) as f64;
    let (roll_mean, pitch_mean) = (mean(roll), mean(pitch));
    let series = [(roll, roll_mean), (pitch, pitch_mean)];
    let mut img = RgbImage::from_pixel(w, h, Rgb([18, 18, 24]));
    let span = rows
        .iter()
        .flat_map(|r| series.map(|(c, m)| (r[c] - m).abs()))
        .fold(0.5f64, f64::max);
    for x in 0..w {
        img.put_pixel(x, h / 2, Rgb([70, 70, 70]));
    }
    let n = rows.len().max(2);
    let x_of = |i: f64| (i / (n - 1) as f64 * (w - 1) as f64) as i64;
    // the shown frame
    let fx = x_of(frame as f64).clamp(0, w as i64 - 1) as u32;
    for y in 0..h {
        img.put_pixel(fx, y, Rgb([110, 110, 60]));
    }
    for ((c, m), color) in series
        .into_iter()
        .zip([Rgb([255u8, 120, 80]), Rgb([90, 200, 255])])
    {
        let mut prev: Option<(i64, i64)> = None;
        for (i, r) in rows.iter().enumerate() {
            let x = x_of(i as f64);
            let y = (h as f64 / 2.0 - (r[c] - m) / span * (h as f64 * 0.42)) as i64;
            if let Some((px, py)) = prev {
                let steps = (x - px).abs().max((y - py).abs()).max(1);
                for s in 0..=steps {
                    let (xx, yy) = (px + (x - px) * s / steps, py + (y - py) * s / steps);
                    if xx >= 0 && yy >= 0 && (xx as u32) < w && (yy as u32) < h {
                        img.put_pixel(xx as u32, yy as u32, color);
                    }
                }
            }
            prev = Some((x, y));
        }
    }
    draw_text(
        &mut img,
        8,
        28,
        &format!(
            "roll (orange) and pitch (blue) {what}, +-{span:.2} deg, {} frames; frame {frame} marked",
            rows.len()
        ),
        TEXT,
        2,
    );
    Ok(img)
}

/// A panel's image, or where its file is absent (real data may lack a
/// modality) a dark tile saying so.
fn or_absent(tile: Result<RgbImage>, what: &str) -> RgbImage {
    tile.unwrap_or_else(|e| {
        let mut img = RgbImage::from_pixel(512, 256, Rgb([30, 30, 30]));
        draw_text(&mut img, 12, 110, &format!("no {what}"), TEXT, 2);
        let cause = format!("{e:#}");
        let short: String = cause.chars().take(60).collect();
        draw_text(&mut img, 12, 140, &short, TEXT, 1);
        img
    })
}

/// Writes the contact sheet of `sequence` (name or index) frame `frame` to
/// `png`. Any dataset of the contract will do (dataset.json names the
/// sequences); a panel whose file is absent says so.
pub fn preview(out: &Path, sequence: Option<&str>, frame: u32, png: &Path) -> Result<()> {
    let ds = Dataset::open(out)?;
    let entry = match sequence {
        None => &ds.sequences[0],
        Some(s) => match s.parse::<usize>() {
            Ok(i) if i < ds.sequences.len() => &ds.sequences[i],
            _ => ds
                .sequences
                .iter()
                .find(|e| e.name == s)
                .with_context(|| format!("no sequence '{s}' in {}", out.display()))?,
        },
    };
    let seq = entry.name.clone();
    if frame >= entry.frames {
        bail!(
            "frame {frame} out of range: sequence {seq} has {} frames",
            entry.frames
        );
    }
    let ext = ds.pal_ext.as_str();
    let f = |dir: &str, e: &str| out.join(frame_file(&seq, dir, frame, e));
    let mut canvas = RgbImage::from_pixel(W, 512 + 256 + 512 + 512 + 40, Rgb([0, 0, 0]));
    draw_text(
        &mut canvas,
        8,
        8,
        &format!("kennel {} / {seq} / frame {frame}", out.display()),
        TEXT,
        3,
    );
    let y0 = 40;
    let raw = or_absent(load_rgb(&f("pal", ext)), "PAL raw image");
    paste(&mut canvas, &raw, 0, y0, 612, 512, "PAL raw");
    let thermal = or_absent(load_rgb(&f("thermal", "png")), "thermal image");
    paste(&mut canvas, &thermal, 616, y0, 640, 512, "thermal AGC");
    let occ = or_absent(occupancy_bev(&f("occ3d", "npz"), 7), "occ3d labels");
    paste(
        &mut canvas,
        &occ,
        1260,
        y0,
        448,
        448,
        "occupancy BEV 25.6 m",
    );
    for (i, c) in Class::ALL.iter().enumerate() {
        let (x, y) = (1714, y0 + 8 + i as u32 * 40);
        fill_rect(&mut canvas, x, y, 24, 24, Rgb(c.color_rgb()));
        draw_text(&mut canvas, x + 30, y + 4, c.name(), TEXT, 2);
    }
    let y1 = y0 + 512;
    let erp = or_absent(load_rgb(&f("pal_erp", ext)), "ERP strip");
    paste(&mut canvas, &erp, 0, y1, W, 256, "PAL ERP strip");
    let y2 = y1 + 256;
    let [s0, dolp, aolp] = match polar_tiles(&f("polar", "png")) {
        Ok(tiles) => tiles,
        Err(e) => {
            let absent = or_absent(Err(e), "polarization image");
            [absent.clone(), absent.clone(), absent]
        }
    };
    paste(&mut canvas, &s0, 0, y2, 612, 512, "polar S0 (gamma 2.2)");
    paste(&mut canvas, &dolp, 616, y2, 612, 512, "DoLP 0-1");
    paste(&mut canvas, &aolp, 1232, y2, 612, 512, "AoLP (hue)");
    let y3 = y2 + 512;
    let lidar = or_absent(lidar_bev(&f("lidar", "bin"), 512), "LiDAR sweep");
    paste(&mut canvas, &lidar, 0, y3, 512, 512, "LiDAR BEV 51.2 m");
    let motion = or_absent(
        motion_plot(&out.join(format!("sequences/{seq}")), frame, W - 520, 512),
        "poses.csv",
    );
    let motion = imageops::resize(&motion, W - 520, 512, imageops::FilterType::Triangle);
    imageops::replace(&mut canvas, &motion, 520, y3 as i64);
    if let Some(dir) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    canvas
        .save(png)
        .with_context(|| format!("cannot write {}", png.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Rgba, RgbaImage};

    #[test]
    fn s0_is_shown_with_the_display_gamma_and_dolp_linearly() {
        // cells of S0 2040 (white), 40 (a night wall: 43 with the gamma, 5
        // at a linear 1/8) and 0, unpolarized; and one fully polarized at 0 deg
        let mut im = RgbaImage::new(8, 2);
        let cells = [[255; 4], [5, 5, 5, 5], [0; 4], [100, 50, 0, 50]];
        for (k, px) in cells.iter().enumerate() {
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                im.put_pixel(2 * k as u32 + dx, dy, Rgba(*px));
            }
        }
        let [s0, dolp, _] = polar_tiles_of(&im);
        let want_night = (255.0 * (40.0f32 / 2040.0).powf(1.0 / 2.2)).round() as u8;
        assert_eq!(want_night, 43);
        let grey = |img: &RgbImage, x: u32| img.get_pixel(x, 0).0[0];
        assert_eq!([grey(&s0, 0), grey(&s0, 1), grey(&s0, 2)], [255, 43, 0]);
        assert_eq!(
            [grey(&dolp, 0), grey(&dolp, 1), grey(&dolp, 3)],
            [0, 0, 255]
        );
    }
}
