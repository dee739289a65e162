//! The PAL camera: one panoramic rendering over the valid band, from which
//! the raw annular image is remapped through the OCam model; the ERP strip
//! is then remapped from the raw image, as the real rig makes it
//! ([`crate::erp_remap`]). The strip's labels come from the panorama's rows
//! along the strip's own rays (exact geometry).

use crate::antialias::EdgeSamples;
use crate::erp::ErpStrip;
use crate::erp_remap::ErpRemap;
use crate::gbuffer::{CameraRays, GBuffer};
use crate::ocam::{OcamModel, VALID_THETA_DEG};
use crate::shading::{floor_i32, sky_radiance, surface_radiance, Exposure};
use glam::{DVec3, Vec3};
use kennel_scenes::lighting::SceneLighting;
use rayon::prelude::*;

/// Side of the square tiles the raw image is remapped in (pixels).
const RAW_TILE: usize = 64;

/// The PAL renderer: rays and remap tables, built once per resolution.
#[derive(Debug)]
pub struct PalRenderer {
    pub ocam: OcamModel,
    pub strip: ErpStrip,
    /// The panorama has the strip's columns and row spacing, extended by
    /// `rows_above` rows upwards and more rows downwards to cover the valid band.
    pub rows_above: u32,
    pub pano_rays: CameraRays,
    /// The raw image's valid pixels and where each samples the panorama,
    /// in the order the remap visits them (see [`RawTaps`]).
    raw_taps: RawTaps,
    /// Where each strip pixel samples the raw image.
    erp_remap: ErpRemap,
}

/// Where one raw pixel samples the panorama: its four neighbours and the
/// bilinear weights of [`bilinear_wrap`], resolved once.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RawTap {
    /// The raw pixel's index, row-major.
    pixel: u32,
    /// The panorama index of the top-left neighbour, with [`WRAPS`] set when
    /// its right neighbour is column 0 and [`FLAT`] when both rows are one
    /// (clamped at the top or bottom).
    corner: u32,
    fx: f32,
    fy: f32,
}

/// [`RawTap::corner`]: the right neighbour wraps to column 0.
const WRAPS: u32 = 1 << 30;
/// [`RawTap::corner`]: the lower row is the upper one.
const FLAT: u32 = 1 << 31;

/// The raw image's valid pixels, band by band of [`RAW_TILE`] rows and, in
/// a band, tile by tile of [`RAW_TILE`] columns, row by row in a tile: a
/// tile reads a compact patch of the panorama (row order jumped a panorama
/// row, 48 KB, per pixel at the sides of the ring). Only the ring's pixels
/// are listed: the remap skips the black centre and corners without a test.
#[derive(Debug)]
struct RawTaps {
    taps: Vec<RawTap>,
    /// `taps[band_start[b]..band_start[b + 1]]` are band b's.
    band_start: Vec<usize>,
}

/// One PAL capture.
#[derive(Debug)]
pub struct PalImages {
    /// Raw annular image, RGB8, ocam.width x ocam.height.
    pub raw_rgb: Vec<u8>,
    /// ERP strip, RGB8.
    pub erp_rgb: Vec<u8>,
    /// The panorama's G-buffer: the whole valid band (elevation -10 .. +45 deg),
    /// what the raw image sees (for the camera mask).
    pub pano_gbuffer: GBuffer,
    /// The samples of the ERP strip within `pano_gbuffer.samples` (its rows, in order).
    pub erp_samples: std::ops::Range<usize>,
}

impl PalImages {
    /// The ERP strip's G-buffer samples (for its ground truth images), row-major.
    pub fn erp_samples(&self) -> &[crate::gbuffer::GSample] {
        &self.pano_gbuffer.samples[self.erp_samples.clone()]
    }
}

impl PalRenderer {
    /// Builds rays and remap tables for images `1/divisor` of the full size.
    pub fn new(divisor: u32) -> PalRenderer {
        let ocam = OcamModel::pal(divisor);
        let strip = ErpStrip::new(divisor);
        let dpr = strip.deg_per_row();
        // ERP latitude -39 at row 0; the band reaches theta -45 (up) and +10 (down)
        let rows_above = ((VALID_THETA_DEG.0 - crate::erp::ERP_LAT0_DEG).abs() / dpr).ceil() as u32;
        let lat_bottom = crate::erp::ERP_LAT0_DEG + crate::erp::ERP_LAT_SPAN_DEG;
        let rows_below = ((VALID_THETA_DEG.1 - lat_bottom) / dpr).ceil() as u32 + 1;
        let rows = rows_above + strip.height + rows_below;
        let w = strip.width;
        let mut dirs = Vec::with_capacity((w * rows) as usize);
        for m in 0..rows {
            for x in 0..w {
                let y = m as f64 - rows_above as f64 + 0.5;
                dirs.push(Some(strip.direction(x as f64 + 0.5, y).as_vec3()));
            }
        }
        let pano_rays = CameraRays {
            width: w,
            height: rows,
            dirs,
        };
        let raw_taps = RawTaps::new(&ocam, &strip, rows_above, (w as usize, rows as usize));
        let erp_remap = ErpRemap::new(&ocam, &strip);
        PalRenderer {
            ocam,
            strip,
            rows_above,
            pano_rays,
            raw_taps,
            erp_remap,
        }
    }

    /// Renders the panorama G-buffer from `world_from_pal` (the OCam frame) by
    /// ray casting, then the images.
    pub fn render(
        &self,
        world: &kennel_scenes::world::WorldAt,
        world_from_pal: &glam::Affine3A,
        frame_key: u64,
    ) -> PalImages {
        let g = GBuffer::render(world, world_from_pal, &self.pano_rays);
        self.images(world, g, &EdgeSamples::none(), frame_key)
    }

    /// The images from the panorama's G-buffer `g` (of `pano_rays`) and its
    /// edge pixels' extra samples `aa`.
    pub fn images(
        &self,
        world: &kennel_scenes::world::WorldAt,
        g: GBuffer,
        aa: &EdgeSamples,
        frame_key: u64,
    ) -> PalImages {
        let l = &world.lighting;
        let exposure = Exposure::for_lighting(l);
        let radiance: Vec<Vec3> = g
            .samples
            .par_iter()
            .enumerate()
            .map(|(i, s)| aa.mean(i, s, |x| shade(l, x, g.origin_world_m)))
            .collect();
        let w = self.pano_rays.width as usize;
        // the strip's rays are rows rows_above .. rows_above + H of the panorama
        let h = self.strip.height as usize;
        let r0 = self.rows_above as usize;
        let raw_rgb = self.remap_raw(&radiance, &exposure, frame_key);
        let erp_rgb = self.erp_remap.remap(&raw_rgb);
        PalImages {
            raw_rgb,
            erp_rgb,
            pano_gbuffer: g,
            erp_samples: r0 * w..(r0 + h) * w,
        }
    }

    /// The raw image from the panorama's radiance (linear RGB, `pano_rays`'
    /// layout): each valid raw pixel samples it bilinearly through the OCam
    /// lookup and is exposed with its own noise; black outside the band.
    fn remap_raw(&self, radiance: &[Vec3], exposure: &Exposure, frame_key: u64) -> Vec<u8> {
        let (w, rows) = (
            self.pano_rays.width as usize,
            self.pano_rays.height as usize,
        );
        debug_assert_eq!(radiance.len(), w * rows);
        let raw_w = self.ocam.width as usize;
        let band_px = raw_w * RAW_TILE;
        let taps = &self.raw_taps;
        let mut raw_rgb = vec![0u8; raw_w * self.ocam.height as usize * 3];
        raw_rgb
            .par_chunks_mut(band_px * 3)
            .enumerate()
            .for_each(|(band, out)| {
                let first = band * band_px;
                for t in &taps.taps[taps.band_start[band]..taps.band_start[band + 1]] {
                    let i = t.pixel as usize;
                    let px = exposure.encode(t.sample(radiance, w), raw_noise_key(frame_key, i));
                    let o = (i - first) * 3;
                    out[o..o + 3].copy_from_slice(&px);
                }
            });
        raw_rgb
    }

    /// The OCam-frame direction of an ERP pixel centre (for masks and tests).
    pub fn erp_direction(&self, x: u32, y: u32) -> DVec3 {
        self.strip.direction(x as f64 + 0.5, y as f64 + 0.5)
    }
}

/// The noise key of raw pixel `pixel` (row-major) under the camera's key:
/// odd, so no two pixels share one.
#[inline]
pub(crate) fn raw_noise_key(camera_key: u64, pixel: usize) -> u64 {
    camera_key ^ ((pixel as u64) << 1 | 1)
}

/// The fractional panorama (x, y) that raw pixel `i` samples, None outside
/// the valid band; the panorama has `rows_above` rows above the strip's.
fn raw_source(ocam: &OcamModel, strip: &ErpStrip, rows_above: u32, i: usize) -> Option<(f32, f32)> {
    let (row, col) = (
        (i / ocam.width as usize) as f64,
        (i % ocam.width as usize) as f64,
    );
    let dir = ocam.cam2world(row, col)?;
    let (x, y) = strip.pixel(dir);
    // pixel centres of the panorama sit at +0.5
    Some(((x - 0.5) as f32, (y + rows_above as f64 - 0.5) as f32))
}

impl RawTap {
    /// Raw pixel `pixel` sampling the `w` x `h` panorama at (x, y), as
    /// [`bilinear_wrap`] does.
    fn new(pixel: usize, w: usize, h: usize, x: f32, y: f32) -> RawTap {
        let (x0, y0) = (floor_i32(x), floor_i32(y));
        let (c0, c1) = (wrap_column(x0, w), wrap_column(x0 + 1, w));
        let (r0, r1) = (clamp_row(y0, h), clamp_row(y0 + 1, h));
        let corner = (r0 * w + c0) as u32;
        assert!(corner < WRAPS, "panorama too large for a tap");
        RawTap {
            pixel: pixel as u32,
            corner: corner | if c1 < c0 { WRAPS } else { 0 } | if r1 == r0 { FLAT } else { 0 },
            fx: x - x0 as f32,
            fy: y - y0 as f32,
        }
    }

    /// The bilinear sample of a panorama `w` pixels wide, [`bilinear_wrap`]'s
    /// arithmetic on the neighbours found once.
    #[inline]
    fn sample(&self, img: &[Vec3], w: usize) -> Vec3 {
        let i00 = (self.corner & (WRAPS - 1)) as usize;
        let i10 = if self.corner & WRAPS != 0 {
            i00 + 1 - w
        } else {
            i00 + 1
        };
        let down = if self.corner & FLAT != 0 { 0 } else { w };
        let top = img[i00].lerp(img[i10], self.fx);
        let bot = img[i00 + down].lerp(img[i10 + down], self.fx);
        top.lerp(bot, self.fy)
    }
}

impl RawTaps {
    /// The taps of the raw image of `ocam` on a panorama of `(w, h)` pixels
    /// (`strip`'s columns, `rows_above` rows above its rows).
    fn new(ocam: &OcamModel, strip: &ErpStrip, rows_above: u32, (w, h): (usize, usize)) -> RawTaps {
        let (raw_w, raw_h) = (ocam.width as usize, ocam.height as usize);
        let bands: Vec<Vec<RawTap>> = (0..raw_h.div_ceil(RAW_TILE))
            .into_par_iter()
            .map(|band| {
                let rows = band * RAW_TILE..((band + 1) * RAW_TILE).min(raw_h);
                let mut taps = Vec::new();
                for x0 in (0..raw_w).step_by(RAW_TILE) {
                    for r in rows.clone() {
                        for col in x0..(x0 + RAW_TILE).min(raw_w) {
                            let i = r * raw_w + col;
                            if let Some((x, y)) = raw_source(ocam, strip, rows_above, i) {
                                taps.push(RawTap::new(i, w, h, x, y));
                            }
                        }
                    }
                }
                taps
            })
            .collect();
        let mut band_start = vec![0];
        for b in &bands {
            band_start.push(band_start.last().unwrap() + b.len());
        }
        RawTaps {
            taps: bands.concat(),
            band_start,
        }
    }
}

/// Column `k` (within -1 ..= w) of a panorama `w` wide, wrapped: one wrap
/// at most, without rem_euclid's integer division.
#[inline]
fn wrap_column(k: i32, w: usize) -> usize {
    let k = if k < 0 { k + w as i32 } else { k };
    (if k >= w as i32 { k - w as i32 } else { k }) as usize
}

/// Row `k` of a panorama `h` high, clamped.
#[inline]
fn clamp_row(k: i32, h: usize) -> usize {
    k.clamp(0, h as i32 - 1) as usize
}

fn shade(l: &SceneLighting, s: &crate::gbuffer::GSample, origin: Vec3) -> Vec3 {
    if s.surface.is_none() {
        return sky_radiance(l, s.dir_world);
    }
    surface_radiance(l, s, origin).total()
}

/// Bilinear sample of a row-major image, wrapping in x, clamping in y: the
/// definition [`RawTap::sample`] is tested against.
#[cfg(test)]
fn bilinear_wrap(img: &[Vec3], w: usize, h: usize, x: f32, y: f32) -> Vec3 {
    let (x0, y0) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    // x0 lies within -1 .. w - 1 (lookups within -0.5 .. w)
    let p = |xx: i32, yy: i32| img[clamp_row(yy, h) * w + wrap_column(xx, w)];
    let top = p(x0, y0).lerp(p(x0 + 1, y0), fx);
    let bot = p(x0, y0 + 1).lerp(p(x0 + 1, y0 + 1), fx);
    top.lerp(bot, fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_strips_samples_are_the_panoramas_rows_along_the_strips_rays() {
        // the ERP strip's G-buffer (its ground truth images) is the slice
        // erp_samples of the panorama: each of its rays is the strip pixel's
        for divisor in [8, 1] {
            let r = PalRenderer::new(divisor);
            let (w, h) = (r.strip.width as usize, r.strip.height as usize);
            let r0 = r.rows_above as usize;
            for y in (0..h).step_by(h / 16) {
                for x in (0..w).step_by(w / 32) {
                    let got = r.pano_rays.dirs[(r0 + y) * w + x].unwrap();
                    let want = r.erp_direction(x as u32, y as u32).as_vec3();
                    assert!((got - want).length() < 1e-6, "{divisor}: ({x}, {y})");
                }
            }
            // one row off is far off (a row is 45 / 512 deg at full resolution)
            let off = r.pano_rays.dirs[(r0 + 1) * w].unwrap();
            assert!((off - r.erp_direction(0, 0).as_vec3()).length() > 1e-3);
        }
    }

    #[test]
    fn the_tiled_raw_remap_equals_the_per_pixel_definition() {
        // divisor 8: 306 x 256 raw pixels, tiles cut at the right and bottom
        let r = PalRenderer::new(8);
        let n = r.pano_rays.dirs.len();
        let radiance: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new((i % 97) as f32 / 97.0, (i % 13) as f32 / 20.0, 0.3))
            .collect();
        let e = Exposure {
            gain: 1.4,
            read_noise: 1.0,
            shot: 0.25,
        };
        let (w, rows) = (r.pano_rays.width as usize, r.pano_rays.height as usize);
        let pixels = r.ocam.width as usize * r.ocam.height as usize;
        let want: Vec<u8> = (0..pixels)
            .flat_map(|i| match raw_source(&r.ocam, &r.strip, r.rows_above, i) {
                None => [0u8; 3],
                Some((x, y)) => {
                    e.encode(bilinear_wrap(&radiance, w, rows, x, y), raw_noise_key(9, i))
                }
            })
            .collect();
        assert_eq!(r.remap_raw(&radiance, &e, 9), want);
        assert!(want.iter().any(|&v| v > 0));
    }

    #[test]
    fn raw_band_is_a_ring_and_lut_points_into_the_panorama() {
        let r = PalRenderer::new(8);
        let (w, h) = (r.ocam.width as usize, r.ocam.height as usize);
        let sources: Vec<_> = (0..w * h)
            .map(|i| raw_source(&r.ocam, &r.strip, r.rows_above, i))
            .collect();
        let valid = sources.iter().filter(|x| x.is_some()).count();
        // one tap per valid pixel, in its band
        let taps = &r.raw_taps;
        assert_eq!(taps.taps.len(), valid);
        let mut seen = vec![false; w * h];
        for b in 0..taps.band_start.len() - 1 {
            for t in &taps.taps[taps.band_start[b]..taps.band_start[b + 1]] {
                let i = t.pixel as usize;
                assert!(sources[i].is_some() && !seen[i], "pixel {i}");
                assert_eq!(i / (w * RAW_TILE), b, "pixel {i}");
                seen[i] = true;
            }
        }
        // ring between rho(-45 deg) ~ 459 and rho(10 deg) ~ 951 full-res px: area pi (951^2 - 459^2) / 64
        let want = std::f64::consts::PI * (951.1f64.powi(2) - 459.0f64.powi(2)) / 64.0;
        assert!(
            ((valid as f64) - want).abs() / want < 0.03,
            "{valid} vs {want}"
        );
        assert!(sources[(h / 2) * w + w / 2].is_none());
        for (x, y) in sources.iter().flatten() {
            assert!(*x >= -0.5 && *x < r.strip.width as f32);
            assert!(*y >= -0.5 && *y < r.pano_rays.height as f32, "{y}");
        }
    }
}
