//! Golden images: every camera image of two fixed frames (the urban street by
//! day and by night, ray-cast G-buffers, 1/8 resolution) against reference
//! PNGs in tests/golden/.
//!
//! Tolerances: per image, the mean absolute difference is at most 0.5 codes
//! (8-bit) or 5 cK (the 16-bit thermal temperature), and at most 1 % of the
//! values differ by more than 2 codes (20 cK). Rendering is deterministic on
//! one machine (tests/cli.rs checks bytes); the tolerance absorbs libm and
//! compiler differences between machines, not changes of the renderer. A
//! change that moves an image on purpose rewrites the references with
//! `KENNEL_BLESS=1 cargo test -p kennel-render --test golden` (which then
//! fails, having compared nothing: rerun without it), and the commit shows
//! the new PNGs.

use glam::{Affine3A, Quat, Vec3};
use image::{ExtendedColorType, ImageEncoder};
use kennel_render::lidar::ScanPattern;
use kennel_render::{CameraPoses, SensorSuite};
use kennel_scenes::{Lighting, Scene, SceneType};
use std::path::{Path, PathBuf};

const DIVISOR: u32 = 8;

/// One image: name, size, channels, 16-bit or not, samples.
struct Image {
    name: String,
    width: u32,
    height: u32,
    color: ExtendedColorType,
    samples: Vec<u16>,
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn render(lighting: Lighting) -> Vec<Image> {
    let scene = Scene::generate(SceneType::UrbanStreet, lighting, 3).unwrap();
    let suite = SensorSuite::new(DIVISOR, ScanPattern::Synthetic);
    let p = scene.corridor_point_m(-7.5);
    let ground = scene.terrain_height_m(p.x, p.y);
    let yaw = Quat::from_rotation_z(0.4);
    let forward = yaw * Quat::from_mat3(&glam::Mat3::from_cols(Vec3::NEG_Y, Vec3::NEG_Z, Vec3::X));
    let cam = Affine3A::from_rotation_translation(forward, Vec3::new(p.x, p.y, ground + 0.5));
    let poses = CameraPoses {
        world_from_pal: Affine3A::from_rotation_translation(
            yaw,
            Vec3::new(p.x, p.y, ground + 0.75),
        ),
        world_from_thermal: cam,
        world_from_polar: cam,
    };
    let f = suite.render_cameras(&scene.at(4.0), &poses, 7, 11);
    let tag = match lighting {
        Lighting::Day => "day",
        Lighting::Night => "night",
    };
    let (ocam, strip) = (&suite.pal.ocam, &suite.pal.strip);
    let bytes = |v: &[u8]| v.iter().map(|&x| x as u16).collect();
    vec![
        Image {
            name: format!("{tag}_pal_raw"),
            width: ocam.width,
            height: ocam.height,
            color: ExtendedColorType::Rgb8,
            samples: bytes(&f.pal.raw_rgb),
        },
        Image {
            name: format!("{tag}_pal_erp"),
            width: strip.width,
            height: strip.height,
            color: ExtendedColorType::Rgb8,
            samples: bytes(&f.pal.erp_rgb),
        },
        Image {
            name: format!("{tag}_thermal_agc"),
            width: suite.thermal.width,
            height: suite.thermal.height,
            color: ExtendedColorType::L8,
            samples: bytes(&f.thermal.agc),
        },
        Image {
            name: format!("{tag}_thermal_raw_ck"),
            width: suite.thermal.width,
            height: suite.thermal.height,
            color: ExtendedColorType::L16,
            samples: f.thermal.raw_ck.clone(),
        },
        Image {
            name: format!("{tag}_polar_mosaic"),
            width: suite.polar.width,
            height: suite.polar.height,
            color: ExtendedColorType::Rgba8,
            samples: bytes(&f.polar_rgba),
        },
    ]
}

fn write_png(path: &Path, img: &Image) {
    let sixteen = matches!(img.color, ExtendedColorType::L16);
    let data: Vec<u8> = match sixteen {
        // the encoder takes 16-bit samples in native order (PNG stores them big-endian)
        true => img.samples.iter().flat_map(|v| v.to_ne_bytes()).collect(),
        false => img.samples.iter().map(|&v| v as u8).collect(),
    };
    let file = std::fs::File::create(path).unwrap();
    image::codecs::png::PngEncoder::new(std::io::BufWriter::new(file))
        .write_image(&data, img.width, img.height, img.color)
        .unwrap();
}

fn read_png(path: &Path) -> (u32, u32, Vec<u16>) {
    let img = image::open(path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; write the references with KENNEL_BLESS=1 cargo test -p kennel-render --test golden",
            path.display()
        )
    });
    let (w, h) = (img.width(), img.height());
    let samples = match img {
        image::DynamicImage::ImageLuma16(b) => b.into_raw(),
        image::DynamicImage::ImageLuma8(b) => b.into_raw().into_iter().map(u16::from).collect(),
        image::DynamicImage::ImageRgb8(b) => b.into_raw().into_iter().map(u16::from).collect(),
        image::DynamicImage::ImageRgba8(b) => b.into_raw().into_iter().map(u16::from).collect(),
        other => panic!("{}: unexpected {:?}", path.display(), other.color()),
    };
    (w, h, samples)
}

/// (mean absolute difference, fraction of values off by more than `far`).
fn difference(a: &[u16], b: &[u16], far: u16) -> (f64, f64) {
    let sum: u64 = a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as u64).sum();
    let off = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.abs_diff(**y) > far)
        .count();
    (sum as f64 / a.len() as f64, off as f64 / a.len() as f64)
}

fn check(lighting: Lighting) {
    let bless = std::env::var_os("KENNEL_BLESS").is_some();
    let dir = golden_dir();
    let mut failures = Vec::new();
    for img in render(lighting) {
        let path = dir.join(format!("{}.png", img.name));
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            write_png(&path, &img);
            continue;
        }
        let (w, h, want) = read_png(&path);
        assert_eq!((w, h), (img.width, img.height), "{}: size", img.name);
        // 16-bit thermal: 10 cK per 8-bit code's tolerance
        let unit = if matches!(img.color, ExtendedColorType::L16) {
            10
        } else {
            1
        };
        let (mean, far) = difference(&img.samples, &want, 2 * unit);
        eprintln!(
            "{}: mean |diff| {mean:.3}, {:.4} % beyond {}",
            img.name,
            far * 100.0,
            2 * unit
        );
        if mean > 0.5 * unit as f64 || far > 0.01 {
            failures.push(format!("{}: mean {mean:.3}, far {far:.4}", img.name));
        }
    }
    assert!(
        !bless,
        "references rewritten in {}: nothing was compared; rerun without KENNEL_BLESS",
        dir.display()
    );
    assert!(failures.is_empty(), "images moved: {failures:?}");
}

#[test]
fn day_images_match_the_references() {
    check(Lighting::Day);
}

#[test]
fn night_images_match_the_references() {
    check(Lighting::Night);
}

#[test]
fn the_comparison_catches_a_changed_image() {
    let a: Vec<u16> = (0..1000).map(|i| (i % 256) as u16).collect();
    assert_eq!(difference(&a, &a, 2), (0.0, 0.0));
    // one in ten values 3 codes off: 1 % beyond 2 codes would pass, 10 % does not
    let b: Vec<u16> = a
        .iter()
        .enumerate()
        .map(|(i, &v)| if i % 10 == 0 { v + 3 } else { v })
        .collect();
    let (mean, far) = difference(&a, &b, 2);
    assert!((mean - 0.3).abs() < 1e-9 && (far - 0.1).abs() < 1e-9);
}
