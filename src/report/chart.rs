//! Line and histogram charts for the reports (`sweep`, `stats`, `compare`):
//! a grid of panels with axes, ticks, a legend and bitmap text, as PNG.

use crate::dataset::draw::draw_text;
use anyhow::{Context, Result};
use image::{Rgb, RgbImage};
use std::path::Path;

/// The colours of successive series (the usual categorical palette).
pub const PALETTE: [Rgb<u8>; 6] = [
    Rgb([31, 119, 180]),
    Rgb([255, 127, 14]),
    Rgb([44, 160, 44]),
    Rgb([214, 39, 40]),
    Rgb([148, 103, 189]),
    Rgb([140, 86, 75]),
];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Points joined by lines, with a marker at each point.
    LineMarkers,
    /// Points joined by lines.
    Line,
    /// A histogram outline: point i spans x_i .. x_{i+1} at height y_i.
    Steps,
    /// Markers only (a scatter).
    Points,
}

/// One data series.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: String,
    pub color: Rgb<u8>,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series in the `k`-th palette colour.
    pub fn new(name: &str, k: usize, style: Style, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            color: PALETTE[k % PALETTE.len()],
            style,
            points,
        }
    }

    /// A line, with markers where they stay apart (40 points or fewer).
    pub fn line(name: &str, k: usize, points: Vec<(f64, f64)>) -> Series {
        let style = match points.len() <= 40 {
            true => Style::LineMarkers,
            false => Style::Line,
        };
        Series::new(name, k, style, points)
    }
}

/// One chart.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis (non-positive values are left out).
    pub log_y: bool,
}

const PANEL_W: u32 = 640;
const PANEL_H: u32 = 400;
const LEFT: u32 = 86;
const RIGHT: u32 = 16;
const TOP: u32 = 46;
const BOTTOM: u32 = 50;
const INK: Rgb<u8> = Rgb([20, 20, 20]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);

/// Tick values covering lo..hi at a 1-2-5 step.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut v = Vec::new();
    let mut t = (lo / step).ceil() * step;
    // at most a dozen ticks: a span of a few ulps at a large magnitude has a
    // step that adding to t does not change
    while t <= hi + step * 1e-9 && v.len() < 12 {
        v.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    v
}

/// A short label for a tick value on an axis whose ticks are `step` apart:
/// as many decimals as the step needs, so neighbouring ticks never read
/// the same (a range of 1e-4 around -0.0249 got two "-0.025" before).
fn tick_label(v: f64, step: f64) -> String {
    let a = v.abs();
    let step = step.abs().max(1e-300);
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        // significant digits down to the step's
        let digits = ((a / step).log10().ceil().max(0.0) as usize).min(15);
        format!("{v:.digits$e}")
    } else {
        let decimals = ((-step.log10()).ceil().max(0.0) as usize).min(15);
        format!("{v:.decimals$}")
    }
}

/// The distance between neighbouring ticks (1 for a lone tick).
fn tick_step(t: &[f64]) -> f64 {
    match t {
        [a, b, ..] => b - a,
        _ => 1.0,
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// A 2-pixel line (Bresenham, doubled).
fn line(img: &mut RgbImage, (x0, y0): (i64, i64), (x1, y1): (i64, i64), c: Rgb<u8>) {
    let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
    let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
    let (mut x, mut y, mut err) = (x0, y0, dx + dy);
    loop {
        put(img, x, y, c);
        put(img, x + 1, y, c);
        put(img, x, y + 1, c);
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

fn rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for yy in y..y + h {
        for xx in x..x + w {
            put(img, xx, yy, c);
        }
    }
}

/// Draws one panel with its top-left corner at (ox, oy).
fn draw_panel(img: &mut RgbImage, p: &Panel, ox: u32, oy: u32) {
    let fy = |y: f64| if p.log_y { y.log10() } else { y };
    let pts: Vec<(f64, f64)> = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.log_y || *y > 0.0))
        .map(|(x, y)| (x, fy(y)))
        .collect();
    // titles in 16 px letters where they fit, else 8 px
    let big = (p.title.len() as u32 * 16) < PANEL_W - 16;
    draw_text(img, ox + 8, oy + 8, &p.title, INK, if big { 2 } else { 1 });
    let (x_px0, x_px1) = ((ox + LEFT) as f64, (ox + PANEL_W - RIGHT) as f64);
    let (y_px0, y_px1) = ((oy + PANEL_H - BOTTOM) as f64, (oy + TOP) as f64);
    if pts.is_empty() {
        draw_text(img, ox + LEFT + 40, oy + PANEL_H / 2, "no data", INK, 2);
        return;
    }
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in &pts {
        x_lo = x_lo.min(*x);
        x_hi = x_hi.max(*x);
        y_lo = y_lo.min(*y);
        y_hi = y_hi.max(*y);
    }
    if !p.log_y && y_lo > 0.0 && y_lo < 0.5 * y_hi {
        y_lo = 0.0;
    }
    if x_hi - x_lo < 1e-12 {
        (x_lo, x_hi) = (x_lo - 0.5, x_hi + 0.5);
    }
    if y_hi - y_lo < 1e-12 {
        (y_lo, y_hi) = (y_lo - 0.5, y_hi + 0.5);
    }
    let pad = 0.05 * (y_hi - y_lo);
    let (y_lo, y_hi) = (y_lo - if y_lo == 0.0 { 0.0 } else { pad }, y_hi + pad);
    let to_px = |x: f64, y: f64| {
        (
            (x_px0 + (x - x_lo) / (x_hi - x_lo) * (x_px1 - x_px0)).round() as i64,
            (y_px0 + (y - y_lo) / (y_hi - y_lo) * (y_px1 - y_px0)).round() as i64,
        )
    };
    let y_ticks = ticks(y_lo, y_hi);
    let y_step = tick_step(&y_ticks);
    for t in y_ticks {
        let (_, py) = to_px(x_lo, t);
        line(img, (x_px0 as i64, py), (x_px1 as i64, py), GRID);
        let label = match p.log_y {
            // the gap to the tick below, in value space
            true => tick_label(10f64.powf(t), 10f64.powf(t) * (1.0 - 10f64.powf(-y_step))),
            false => tick_label(t, y_step),
        };
        let w = label.len() as i64 * 8;
        draw_text(
            img,
            (ox + LEFT - 6).saturating_sub(w as u32),
            (py - 4).max(0) as u32,
            &label,
            INK,
            1,
        );
    }
    let x_ticks = ticks(x_lo, x_hi);
    let x_step = tick_step(&x_ticks);
    for t in x_ticks {
        let (px, _) = to_px(t, y_lo);
        line(img, (px, y_px0 as i64), (px, y_px0 as i64 + 5), INK);
        let label = tick_label(t, x_step);
        let w = label.len() as i64 * 8;
        draw_text(
            img,
            (px - w / 2).max(0) as u32,
            y_px0 as u32 + 9,
            &label,
            INK,
            1,
        );
    }
    line(
        img,
        (x_px0 as i64, y_px0 as i64),
        (x_px1 as i64, y_px0 as i64),
        INK,
    );
    line(
        img,
        (x_px0 as i64, y_px0 as i64),
        (x_px0 as i64, y_px1 as i64),
        INK,
    );
    draw_text(img, ox + LEFT, oy + PANEL_H - 20, &p.x_label, INK, 1);
    draw_text(img, ox + 8, oy + TOP - 14, &p.y_label, INK, 1);
    for (k, s) in p.series.iter().enumerate() {
        let sp: Vec<(i64, i64)> = s
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.log_y || *y > 0.0))
            .map(|&(x, y)| to_px(x, fy(y)))
            .collect();
        match s.style {
            Style::Line | Style::LineMarkers => {
                for w in sp.windows(2) {
                    line(img, w[0], w[1], s.color);
                }
                if s.style == Style::LineMarkers {
                    for &(x, y) in &sp {
                        rect(img, x - 3, y - 3, 7, 7, s.color);
                    }
                }
            }
            Style::Points => {
                for &(x, y) in &sp {
                    rect(img, x - 2, y - 2, 5, 5, s.color);
                }
            }
            Style::Steps => {
                for w in sp.windows(2) {
                    line(img, w[0], (w[1].0, w[0].1), s.color);
                    line(img, (w[1].0, w[0].1), w[1], s.color);
                }
            }
        }
        let (lx, ly) = (ox + PANEL_W - RIGHT - 170, oy + TOP + 6 + 14 * k as u32);
        rect(img, lx as i64, ly as i64, 10, 10, s.color);
        draw_text(img, lx + 14, ly + 1, &s.name, INK, 1);
    }
}

/// Renders `panels` in a grid of `cols` columns under `title` to a PNG.
pub fn render(title: &str, panels: &[Panel], cols: u32, png: &Path) -> Result<()> {
    let cols = cols.max(1);
    let rows = (panels.len() as u32).div_ceil(cols).max(1);
    let mut img = RgbImage::from_pixel(cols * PANEL_W, 36 + rows * PANEL_H, Rgb([252, 252, 252]));
    draw_text(&mut img, 10, 10, title, INK, 2);
    for (i, p) in panels.iter().enumerate() {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        draw_panel(&mut img, p, c * PANEL_W, 36 + r * PANEL_H);
    }
    if let Some(d) = png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    img.save(png)
        .with_context(|| format!("cannot write {}", png.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_fall_on_round_steps_inside_the_range() {
        let t: Vec<f64> = ticks(0.0, 1.0)
            .iter()
            .map(|t| (t * 1e6).round() / 1e6)
            .collect();
        assert_eq!(t, vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(ticks(0.0, 4.0), vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        let t = ticks(-3.0, 47.0);
        assert_eq!(t.first(), Some(&0.0));
        assert_eq!(t.last(), Some(&40.0));
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(40.0, 10.0), "40");
        assert_eq!(tick_label(1e-5, 1e-5), "1e-5");
        assert_eq!(tick_label(1.5e6, 5e5), "1.5e6");
        // a narrow range: every tick its own label
        let t = ticks(-0.024930, -0.024839);
        let labels: Vec<String> = t.iter().map(|&v| tick_label(v, tick_step(&t))).collect();
        assert!(labels.len() >= 3, "{labels:?}");
        for w in labels.windows(2) {
            assert_ne!(w[0], w[1], "{labels:?}");
        }
        assert_eq!(labels[0], "-0.02492");
        // a log axis over a tenth of a decade: 1, 1.02, 1.05 ... apart
        let t = ticks(0.0, 0.1);
        let step = tick_step(&t);
        let labels: Vec<String> = t
            .iter()
            .map(|&v| tick_label(10f64.powf(v), 10f64.powf(v) * (1.0 - 10f64.powf(-step))))
            .collect();
        for w in labels.windows(2) {
            assert_ne!(w[0], w[1], "{labels:?}");
        }
        // a span of one ulp at 1e6 ends
        assert!(ticks(1e6, 1e6 + 1e-10).len() <= 12);
    }

    #[test]
    fn a_series_is_drawn_in_its_colour_and_an_empty_panel_says_so() {
        let dir = tempfile::Builder::new()
            .prefix("kennel-chart-")
            .tempdir()
            .unwrap();
        let png = dir.path().join("c.png");
        let p = Panel {
            title: "t".into(),
            series: vec![Series {
                name: "a".into(),
                color: PALETTE[3],
                style: Style::LineMarkers,
                points: vec![(0.0, 0.0), (1.0, 1.0), (2.0, f64::NAN)],
            }],
            ..Default::default()
        };
        render("chart", &[p, Panel::default()], 2, &png).unwrap();
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (2 * PANEL_W, 36 + PANEL_H));
        let red = img.pixels().filter(|px| **px == PALETTE[3]).count();
        // the diagonal (about 540 x 2 px), the two markers and the legend swatch
        assert!((800..2500).contains(&red), "{red}");
        // "no data" in 16 px letters (7 x 16 px) where the empty panel's plot would be
        let ink_in = |ox: u32| {
            let (x0, y0) = (ox + LEFT + 40, 36 + PANEL_H / 2);
            (x0..x0 + 7 * 16)
                .flat_map(|x| (y0..y0 + 16).map(move |y| (x, y)))
                .filter(|&(x, y)| *img.get_pixel(x, y) == INK)
                .count()
        };
        assert!(ink_in(PANEL_W) > 150, "{}", ink_in(PANEL_W));
        assert_eq!(ink_in(0), 0, "the drawn panel has no such text");
    }
}
