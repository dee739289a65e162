//! The paper-style preprocessing of one frame: every image resized to the
//! network's input size (the sensor's full resolution times `image_scale`,
//! rounded to a multiple of 32 as the encoder needs) and normalised; the
//! polarization mosaic binned per angle; the switchable augmentation.
//!
//! Normalisation: the ERP strip with the ImageNet mean and standard deviation
//! (the ResNet-18 convention SurroundOcc-style pipelines use); thermal AGC and
//! the polarization angles, which have no such statistics, as (v / 255 - 0.5) / 0.25.
//!
//! Augmentation (train only, drawn per sample from the seed, epoch and
//! position): a left-right mirror of the whole scene about the LiDAR's x-z
//! plane (y -> -y: the ERP strip, thermal and polarization images flipped
//! left-right, the polarization's 45 and 135 degree channels swapped, LiDAR
//! y negated, the label grid flipped along y; the model splats a mirrored
//! sample's image features along the rays they were seen on and mirrors the
//! BEV, `kennel_model::view::LiftSplat::forward_mirrored`, so the geometry
//! is exact for the real rig's yaw, principal points and offsets), and a
//! brightness gain of 0.8..1.2 on the images.

use image::imageops::{self, FilterType};
use image::{ImageBuffer, Luma, Pixel, Rgb, Rgba};
use kennel_model::voxelhound::Modality;
use kennel_render::erp::ErpStrip;
use kennel_render::pinhole::PinholeModel;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// ImageNet statistics (RGB, fractions of full scale).
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// The sensor's full-resolution image size (width, height) of an image modality.
pub fn full_size(m: Modality) -> (u32, u32) {
    match m {
        Modality::C => {
            let s = ErpStrip::new(1);
            (s.width, s.height)
        }
        Modality::T => {
            let p = PinholeModel::thermal(1);
            (p.width, p.height)
        }
        Modality::P => {
            let p = PinholeModel::polar(1);
            (p.width, p.height)
        }
        Modality::L => (0, 0),
    }
}

/// The network input size (width, height) at `scale` of the full resolution:
/// the nearest multiple of 32, at least 32.
pub fn input_size(m: Modality, scale: f64) -> (usize, usize) {
    let (w, h) = full_size(m);
    let r = |n: u32| (((n as f64 * scale) / 32.0).round() as usize).max(1) * 32;
    (r(w), r(h))
}

/// One sample's augmentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Augment {
    pub mirror: bool,
    pub gain: f32,
}

impl Augment {
    pub const NONE: Augment = Augment {
        mirror: false,
        gain: 1.0,
    };

    /// The augmentation of sample `position` of `epoch` (same inputs, same draw).
    pub fn draw(seed: u64, epoch: u64, position: u64) -> Augment {
        let mut rng = ChaCha8Rng::seed_from_u64(
            seed ^ epoch.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ position.wrapping_mul(0xD1B5_4A32_D192_ED03),
        );
        Augment {
            mirror: rng.random_bool(0.5),
            gain: rng.random_range(0.8..1.2),
        }
    }
}

fn resized<P>(
    img: ImageBuffer<P, Vec<f32>>,
    w: usize,
    h: usize,
    aug: Augment,
) -> ImageBuffer<P, Vec<f32>>
where
    P: Pixel<Subpixel = f32> + 'static,
{
    let mut img = if (img.width() as usize, img.height() as usize) == (w, h) {
        img
    } else {
        imageops::resize(&img, w as u32, h as u32, FilterType::Triangle)
    };
    // about the image's centre: pixel u takes pixel w - 1 - u, so the
    // flipped image is what the mirrored rig (each ray y -> -y) sees of the
    // mirrored scene, pixel for pixel, and the encoder stands to its rays
    // as to the plain image's. (Flipping about another column to line the
    // flipped-back features up with the plain image's columns was tried:
    // it turns the encoder's own offset of a feature from its ray, 3.5 px
    // for the stride-8 grid's block centres, to the other side for mirrored
    // samples, 7 px between the two.)
    if aug.mirror {
        imageops::flip_horizontal_in_place(&mut img);
    }
    img
}

/// Interleaved pixels to planar channels, each normalised by (v * gain - mean) / std.
fn planar(data: &[f32], channels: usize, mean: &[f32], std: &[f32], gain: f32) -> Vec<f32> {
    let n = data.len() / channels;
    let mut out = vec![0.0; data.len()];
    for (i, px) in data.chunks_exact(channels).enumerate() {
        for c in 0..channels {
            out[c * n + i] = (px[c] * gain - mean[c]) / std[c];
        }
    }
    out
}

/// The ERP strip as a normalised (3, h, w) plane set.
pub fn erp_input(img: &image::RgbImage, w: usize, h: usize, aug: Augment) -> Vec<f32> {
    let f: ImageBuffer<Rgb<f32>, Vec<f32>> =
        ImageBuffer::from_fn(img.width(), img.height(), |x, y| {
            let p = img.get_pixel(x, y).0;
            Rgb(p.map(|v| v as f32 / 255.0))
        });
    planar(
        &resized(f, w, h, aug),
        3,
        &IMAGENET_MEAN,
        &IMAGENET_STD,
        aug.gain,
    )
}

/// Thermal AGC as a normalised (1, h, w) plane.
pub fn thermal_input(img: &image::GrayImage, w: usize, h: usize, aug: Augment) -> Vec<f32> {
    let f: ImageBuffer<Luma<f32>, Vec<f32>> =
        ImageBuffer::from_fn(img.width(), img.height(), |x, y| {
            Luma([img.get_pixel(x, y).0[0] as f32 / 255.0])
        });
    planar(&resized(f, w, h, aug), 1, &[0.5], &[0.25], aug.gain)
}

/// The polarization buffer (RGBA = I0, I45, I90, I135, each a BayerRG mosaic)
/// as a normalised (4, h, w) plane set: each 2 x 2 Bayer cell (R, G, G, B)
/// averaged per angle first, so the colour pattern does not alias. Mirrored,
/// a polarizer at angle a from the image's +x axis lies at 180 - a, so the
/// 45 and 135 degree channels trade places (0 and 90 keep theirs): the
/// mirrored scene's light passes the mirrored polarizers.
pub fn polar_input(img: &image::RgbaImage, w: usize, h: usize, aug: Augment) -> Vec<f32> {
    let (bw, bh) = ((img.width() / 2).max(1), (img.height() / 2).max(1));
    let f: ImageBuffer<Rgba<f32>, Vec<f32>> = ImageBuffer::from_fn(bw, bh, |x, y| {
        let mut s = [0.0f32; 4];
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (px, py) = (
                (2 * x + dx).min(img.width() - 1),
                (2 * y + dy).min(img.height() - 1),
            );
            let p = img.get_pixel(px, py).0;
            for c in 0..4 {
                s[c] += p[c] as f32 / (4.0 * 255.0);
            }
        }
        if aug.mirror {
            s.swap(1, 3);
        }
        Rgba(s)
    });
    planar(&resized(f, w, h, aug), 4, &[0.5; 4], &[0.25; 4], aug.gain)
}

/// The part of a polarization image of `model`'s size that
/// [`polar_input`] bins: whole 2 x 2 cells, so an odd last column or row
/// (1224 / 8 = 153 columns) is left out. The same intrinsics over that
/// extent: the feature rays of the binned image
/// (`crate::dataset::rays::pinhole_rays` over it), where the full width
/// would put the last feature columns a written pixel off.
pub fn polar_input_extent(model: &PinholeModel) -> PinholeModel {
    PinholeModel {
        width: (model.width / 2 * 2).max(2),
        height: (model.height / 2 * 2).max(2),
        ..*model
    }
}

/// LiDAR points mirrored with the scene (y -> -y) when the augmentation says so.
pub fn lidar_input(points: &[[f32; 4]], aug: Augment) -> Vec<[f32; 4]> {
    points
        .iter()
        .map(|p| {
            if aug.mirror {
                [p[0], -p[1], p[2], p[3]]
            } else {
                *p
            }
        })
        .collect()
}

/// A dense x-major (64, 64, 16) label grid mirrored along y when the augmentation says so.
pub fn labels_input(labels: &[u8], aug: Augment) -> Vec<u8> {
    use kennel_model::grid::{GRID_XY, GRID_Z};
    if !aug.mirror {
        return labels.to_vec();
    }
    let mut out = vec![0u8; labels.len()];
    for x in 0..GRID_XY {
        for y in 0..GRID_XY {
            let (src, dst) = (
                (x * GRID_XY + y) * GRID_Z,
                (x * GRID_XY + GRID_XY - 1 - y) * GRID_Z,
            );
            out[dst..dst + GRID_Z].copy_from_slice(&labels[src..src + GRID_Z]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polar_feature_rays_look_through_the_binned_cells_centres() {
        let model = PinholeModel::polar(8);
        assert_eq!((model.width, model.height), (153, 128));
        let extent = polar_input_extent(&model);
        assert_eq!((extent.width, extent.height), (152, 128));
        // one feature per binned cell: cell (a, b) averages written pixels
        // 2a, 2a + 1 (and rows likewise), whose centre is x = 2a + 0.5
        let ext = kennel_render::rig::Rig::panommocc(0.0, 0.0).polar;
        let (w, h) = (76, 64);
        let rays = crate::dataset::rays::pinhole_rays(&extent, &ext, w, h);
        let lidar_from_camera = ext.lidar_from_camera();
        let mut worst_deg = 0.0f64;
        for b in 0..h {
            for a in 0..w {
                let want = lidar_from_camera
                    .transform_vector3(
                        model
                            .unproject(2.0 * a as f64 + 0.5, 2.0 * b as f64 + 0.5)
                            .as_vec3(),
                    )
                    .normalize();
                let got = glam::Vec3::from(rays.directions[b * w + a]);
                worst_deg =
                    worst_deg.max(got.dot(want).clamp(-1.0, 1.0).acos().to_degrees() as f64);
            }
        }
        // f32 directions; the full 153 columns were 0.37 deg off at the right edge
        assert!(worst_deg < 0.01, "{worst_deg} deg");
        let full = crate::dataset::rays::pinhole_rays(&model, &ext, w, h);
        let last = glam::Vec3::from(full.directions[w - 1]);
        let want = glam::Vec3::from(rays.directions[w - 1]);
        assert!(
            last.dot(want).acos().to_degrees() > 0.2,
            "the test tells them apart"
        );
    }

    #[test]
    fn input_sizes_are_the_sensors_scaled_to_multiples_of_32() {
        assert_eq!(input_size(Modality::C, 0.125), (512, 64));
        assert_eq!(input_size(Modality::C, 1.0), (4096, 512));
        // thermal 640 x 512 at 1/8 is 80 x 64: 80 rounds to 96 (2.5 -> 3 blocks)
        assert_eq!(input_size(Modality::T, 0.125), (96, 64));
        // polarization 1224 x 1024 at 1/8 is 153 x 128
        assert_eq!(input_size(Modality::P, 0.125), (160, 128));
        assert_eq!(input_size(Modality::T, 0.01), (32, 32));
    }

    #[test]
    fn normalisation_and_mirror_are_exact() {
        // a 4 x 2 strip at its own size: values land per channel, mirrored columns
        let img = image::RgbImage::from_fn(4, 2, |x, y| image::Rgb([(10 * x + y) as u8, 0, 255]));
        let plain = erp_input(&img, 4, 2, Augment::NONE);
        let n = 8;
        let want = |v: f32, c: usize| (v / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        assert!((plain[1] - want(10.0, 0)).abs() < 1e-6);
        assert!((plain[n] - want(0.0, 1)).abs() < 1e-6);
        assert!((plain[2 * n] - want(255.0, 2)).abs() < 1e-6);
        let mirrored = erp_input(
            &img,
            4,
            2,
            Augment {
                mirror: true,
                gain: 1.0,
            },
        );
        for y in 0..2 {
            for x in 0..4 {
                assert_eq!(mirrored[y * 4 + x], plain[y * 4 + 3 - x]);
            }
        }
        // labels flip along y, LiDAR y negated
        let mut labels = vec![0u8; 64 * 64 * 16];
        labels[(5 * 64 + 2) * 16 + 3] = 7;
        let m = labels_input(
            &labels,
            Augment {
                mirror: true,
                gain: 1.0,
            },
        );
        assert_eq!(m[(5 * 64 + 61) * 16 + 3], 7);
        assert_eq!(m.iter().filter(|&&v| v != 0).count(), 1);
        let p = lidar_input(
            &[[1.0, 2.0, 3.0, 4.0]],
            Augment {
                mirror: true,
                gain: 1.0,
            },
        );
        assert_eq!(p, vec![[1.0, -2.0, 3.0, 4.0]]);
        // a voxel at y index j covers [-12.8 + 0.4 j, ...): y -> -y maps j to 63 - j
        assert_eq!(
            kennel_model::grid::voxel_of([0.1, 0.5, 0.1]).map(|v| v[1]),
            Some(33)
        );
        assert_eq!(
            kennel_model::grid::voxel_of([0.1, -0.5, 0.1]).map(|v| v[1]),
            Some(30)
        );
    }

    #[test]
    fn polar_binning_averages_each_bayer_cell_per_angle() {
        // angle c carries 40 c + the cell's colour offset (R 0, G 8, B 16)
        let img = image::RgbaImage::from_fn(4, 4, |x, y| {
            let off = [[0u8, 8], [8, 16]][(y % 2) as usize][(x % 2) as usize];
            image::Rgba([off, 40 + off, 80 + off, 120 + off])
        });
        let v = polar_input(&img, 2, 2, Augment::NONE);
        for c in 0..4 {
            let mean = (40.0 * c as f32 + 8.0) / 255.0;
            assert!(
                (v[c * 4] - (mean - 0.5) / 0.25).abs() < 1e-5,
                "{c}: {}",
                v[c * 4]
            );
        }
        // mirrored: columns flip, and I45 and I135 trade places
        let img = image::RgbaImage::from_fn(4, 2, |x, _| {
            image::Rgba([x as u8, 40 + x as u8, 80 + x as u8, 120 + x as u8])
        });
        let plain = polar_input(&img, 2, 1, Augment::NONE);
        let mirrored = polar_input(
            &img,
            2,
            1,
            Augment {
                mirror: true,
                gain: 1.0,
            },
        );
        for (c, from) in [(0, 0), (1, 3), (2, 2), (3, 1)] {
            for x in 0..2 {
                assert_eq!(mirrored[c * 2 + x], plain[from * 2 + 1 - x], "{c} {x}");
            }
        }
    }

    #[test]
    fn augmentation_draws_are_seeded() {
        assert_eq!(Augment::draw(3, 1, 7), Augment::draw(3, 1, 7));
        let draws: Vec<Augment> = (0..200).map(|i| Augment::draw(3, 0, i)).collect();
        let mirrored = draws.iter().filter(|a| a.mirror).count();
        // a fair coin: 100 +- 4 sigma (sigma ~7)
        assert!((72..=128).contains(&mirrored), "{mirrored}");
        assert!(draws.iter().all(|a| (0.8..1.2).contains(&a.gain)));
    }
}
