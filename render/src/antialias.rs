//! Anti-aliasing by supersampling the edges of a camera's G-buffer.
//!
//! One ray per pixel leaves stair steps wherever a pixel straddles two
//! surfaces. The pixels next to a change of surface (another object, the
//! sky), a jump in range or a crease in the normal get three more rays,
//! which with the centre's make four samples spread evenly over the pixel
//! (the three on a circle of 0.35 pixel, 120 degrees apart); their radiance
//! (RGB, thermal) is averaged, the pixel's coverage-weighted colour
//! to within the four samples. The sub-pixel rays are the pixel's ray moved
//! along the central differences of its neighbours' rays, so any camera
//! model works without knowing it. They are cast by the G-buffer's source:
//! against the BVH for the ray caster, through the frame's rasterized views
//! for the rasterizers (`resolve::FrameVisibility`, by the sub-pixel rays'
//! rule of `resolve`; there 1.6-2.1 % of the edge pixels' sub-pixel samples
//! at full resolution see another surface than a BVH ray would, at
//! silhouettes finer than a texel). A sub-pixel sample on the centre's
//! surface (same surface, range within 5 %, normal within 18 degrees) takes
//! the centre's sun shadow and lamp light; the others get their own sun
//! shadow test, and the lamp light of the first of the four neighbouring
//! pixels on whose surface they lie (across an edge, most do: at night on
//! the campus 65 % fewer lamp tests, the anti-aliasing 1.1-1.2x faster; the
//! polarization image 0.16-0.18 % of the pixels other, by 3 codes on average)
//! or, where none is, their own lamp tests.
//! The labels (class, instance, depth) keep the pixel centre's sample.
//!
//! The polarization camera's edge pixels take their four samples instead
//! at the centres of the 2 x 2 micro-pixels of its polarizer super-pixel
//! ([`SubpixelLayout::PolarizerQuadrants`]): each angle's channel keeps its
//! own micro-pixel's sample, as the real division-of-focal-plane sensor's
//! four angles each see their own quarter of the pixel. So intensity edges
//! show the false polarization such sensors are known for (the angles
//! disagree where the scene changes within a super-pixel).

use crate::gbuffer::{CameraRays, GBuffer, GSample};
use crate::shadows::{CameraLight, ShadowSampling};
use glam::Vec3;
use kennel_scenes::world::WorldAt;
use rayon::prelude::*;

/// Sub-pixel offsets (pixels, x right and y down) of the extra samples.
pub const OFFSETS: [(f32, f32); 3] = [(0.0, -0.35), (0.303_109, 0.175), (-0.303_109, 0.175)];

/// The micro-pixel centres (output pixels, x right and y down) of the
/// polarizer super-pixel, in the output's channel order 0, 45, 90, 135 deg
/// (RIG.md: top-left 90, top-right 45, bottom-left 135, bottom-right 0).
pub const POLARIZER_OFFSETS: [(f32, f32); 4] =
    [(0.25, 0.25), (0.25, -0.25), (-0.25, -0.25), (-0.25, 0.25)];

/// Where a camera's edge pixels take their samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SubpixelLayout {
    /// The centre and the three [`OFFSETS`], averaged into the pixel.
    #[default]
    Spread,
    /// The four [`POLARIZER_OFFSETS`], one per polarizer angle, in channel order.
    PolarizerQuadrants,
}
/// Neighbours whose ranges differ by more than this fraction mark an edge.
const RANGE_JUMP: f32 = 0.05;
/// Neighbours whose normals differ by more than about 18 degrees mark an edge.
const CREASE_COS: f32 = 0.95;

/// The extra samples of a G-buffer's edge pixels.
#[derive(Clone, Debug, Default)]
pub struct EdgeSamples {
    /// Per pixel, the index of its first sample in `samples` (`u32::MAX`: none).
    slot: Vec<u32>,
    /// Per edge pixel its centre sample, then one per [`OFFSETS`] (the
    /// spread layout) or one per polarizer angle; shadows and, as the
    /// camera's [`CameraLight`] asks, lamp light applied.
    pub samples: Vec<GSample>,
    /// Where the samples were taken.
    layout: SubpixelLayout,
}

/// Samples per edge pixel: the centre and the extra ones.
const PER_PIXEL: usize = OFFSETS.len() + 1;

/// True when sample `x` lies on the surface of the centre sample `c`, close
/// enough to share its shadows.
fn on_same_surface(x: &GSample, c: &GSample) -> bool {
    x.surface.is_some()
        && x.surface == c.surface
        && (x.range_m - c.range_m).abs() <= RANGE_JUMP * c.range_m
        && x.normal_world.dot(c.normal_world) >= CREASE_COS
}

/// True when pixels `a` and `b` see different things (see the module's notes).
fn differ(a: &GSample, b: &GSample) -> bool {
    if a.is_invalid() || b.is_invalid() {
        return false;
    }
    if a.surface != b.surface {
        return true;
    }
    a.surface.is_some()
        && ((a.range_m - b.range_m).abs() > RANGE_JUMP * a.range_m.min(b.range_m)
            || a.normal_world.dot(b.normal_world) < CREASE_COS)
}

impl EdgeSamples {
    /// No extra samples (anti-aliasing off).
    pub fn none() -> EdgeSamples {
        EdgeSamples::default()
    }

    /// The extra samples of `g`'s edge pixels (`rays`: the camera-frame rays
    /// `g` was made from), with sun shadows (cast by `light.sun_casters`)
    /// and, when `light.lamps`, lamp light. `cast(pixel, dir)` gives the
    /// sample of a camera-frame ray through `pixel`.
    pub fn new(
        world: &WorldAt,
        rays: &CameraRays,
        g: &GBuffer,
        lamp_face: u32,
        layout: SubpixelLayout,
        light: CameraLight,
        cast: &(dyn Fn(usize, Vec3) -> GSample + Sync),
    ) -> EdgeSamples {
        let (w, h) = (g.width as usize, g.height as usize);
        let s = &g.samples;
        let edges = edge_pixels(g);
        let mut slot = vec![u32::MAX; w * h];
        for (k, &i) in edges.iter().enumerate() {
            slot[i] = (k * PER_PIXEL) as u32;
        }
        let origin = g.origin_world_m;
        // the first of pixel i's four neighbours on whose surface sample x lies
        let neighbour_of = |x: &GSample, i: usize| -> Option<usize> {
            let (px, py) = (i % w, i / w);
            [
                (px + 1 < w).then(|| i + 1),
                (px > 0).then(|| i - 1),
                (py + 1 < h).then(|| i + w),
                (py > 0).then(|| i - w),
            ]
            .into_iter()
            .flatten()
            .find(|&j| on_same_surface(x, &s[j]))
        };
        // collected per pixel into a vector of its exact size (a flat map
        // grew it, with copies and fresh zeroed pages: 4 % of kennel bench's
        // cycles), then flattened in place
        let samples: Vec<[GSample; PER_PIXEL]> = edges
            .par_iter()
            .with_min_len(256)
            .map(|&i| {
                let c = s[i];
                let sample = |d: Option<Vec3>| match d {
                    Some(d) => {
                        let mut x = cast(i, d);
                        if on_same_surface(&x, &c) {
                            (x.sun_visible, x.lamp_irradiance_rgb, x.lamp_glint_rgb) =
                                (c.sun_visible, c.lamp_irradiance_rgb, c.lamp_glint_rgb);
                        } else if let Some(j) = neighbour_of(&x, i) {
                            (x.lamp_irradiance_rgb, x.lamp_glint_rgb) =
                                (s[j].lamp_irradiance_rgb, s[j].lamp_glint_rgb);
                        }
                        x
                    }
                    None => c,
                };
                match layout {
                    SubpixelLayout::Spread => {
                        let [a, b, d] = subpixel_rays(rays, i, &OFFSETS).map(sample);
                        [c, a, b, d]
                    }
                    SubpixelLayout::PolarizerQuadrants => {
                        subpixel_rays(rays, i, &POLARIZER_OFFSETS).map(sample)
                    }
                }
            })
            .collect();
        let mut samples = samples.into_flattened();
        // the sun shadows of the samples off the centre's surface (the
        // centre's own, first of the spread layout, has them), and the lamp
        // light of those off every neighbour's surface too
        // (in parallel: serial, one frame's wall time waited 2.4-9.0 ms a
        // camera for these scans)
        let off_centre: Vec<usize> = (0..samples.len())
            .into_par_iter()
            .filter(|&k| {
                let centre = &s[edges[k / PER_PIXEL]];
                let is_centre = layout == SubpixelLayout::Spread && k % PER_PIXEL == 0;
                !is_centre && !on_same_surface(&samples[k], centre)
            })
            .collect();
        let unlit: Vec<usize> = match light.lamps {
            true => off_centre
                .par_iter()
                .copied()
                .filter(|&k| neighbour_of(&samples[k], edges[k / PER_PIXEL]).is_none())
                .collect(),
            false => Vec::new(),
        };
        let tested = |picked: &[usize], samples: &[GSample]| GBuffer {
            width: picked.len() as u32,
            height: 1,
            origin_world_m: origin,
            samples: picked.iter().map(|&k| samples[k]).collect(),
        };
        let mut sun = tested(&off_centre, &samples);
        sun.add_sun_shadows(world, ShadowSampling::EveryPixel, light.sun_casters);
        // taken out: these odd-sized buffers go to the allocator, not the pool
        for (&k, x) in off_centre.iter().zip(std::mem::take(&mut sun.samples)) {
            samples[k].sun_visible = x.sun_visible;
        }
        let mut lamps = tested(&unlit, &samples);
        lamps.add_lamp_light(world, lamp_face, ShadowSampling::EveryPixel);
        for (&k, x) in unlit.iter().zip(std::mem::take(&mut lamps.samples)) {
            (samples[k].lamp_irradiance_rgb, samples[k].lamp_glint_rgb) =
                (x.lamp_irradiance_rgb, x.lamp_glint_rgb);
        }
        EdgeSamples {
            slot,
            samples,
            layout,
        }
    }

    /// Where the edge pixels' samples were taken.
    pub fn layout(&self) -> SubpixelLayout {
        self.layout
    }

    /// Pixels with extra samples.
    pub fn edge_pixels(&self) -> usize {
        self.samples.len() / PER_PIXEL
    }

    /// The samples of pixel `i` (the spread layout: its centre first; the
    /// polarizer's: one per angle, in channel order), if it has extra ones.
    #[inline]
    pub fn of_pixel(&self, i: usize) -> Option<&[GSample]> {
        let k = *self.slot.get(i)?;
        (k != u32::MAX).then(|| &self.samples[k as usize..k as usize + PER_PIXEL])
    }

    /// `f` of pixel `i`: the mean over its samples, or of `center`.
    #[inline]
    pub fn mean<T>(&self, i: usize, center: &GSample, f: impl Fn(&GSample) -> T) -> T
    where
        T: std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>,
    {
        match self.of_pixel(i) {
            None => f(center),
            Some(sub) => {
                let mut acc = f(&sub[0]);
                for x in &sub[1..] {
                    acc = acc + f(x);
                }
                acc * (1.0 / sub.len() as f32)
            }
        }
    }
}

/// The pixels of `g` that differ from one of their four neighbours, in order.
fn edge_pixels(g: &GBuffer) -> Vec<usize> {
    let (w, h) = (g.width as usize, g.height as usize);
    let s = &g.samples;
    // each neighbour pair is compared once (`differ` is symmetric): per
    // pixel bit 0 for its right neighbour, bit 1 for the one below; row
    // by row, so that no pixel needs a division for its column and row
    let mut pairs = vec![0u8; w * h];
    pairs.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let row = &s[y * w..(y + 1) * w];
        let below = (y + 1 < h).then(|| &s[(y + 1) * w..(y + 2) * w]);
        for x in 0..w {
            let c = &row[x];
            let right = x + 1 < w && differ(c, &row[x + 1]);
            let down = below.is_some_and(|b| differ(c, &b[x]));
            out[x] = u8::from(right) | (u8::from(down) << 1);
        }
    });
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let row = &pairs[y * w..(y + 1) * w];
            let above = (y > 0).then(|| &pairs[(y - 1) * w..y * w]);
            (0..w)
                .filter(move |&x| {
                    row[x] != 0
                        || (x > 0 && row[x - 1] & 1 != 0)
                        || above.is_some_and(|a| a[x] & 2 != 0)
                })
                .map(move |x| y * w + x)
        })
        .collect()
}

/// The camera-frame rays through `offsets` of pixel `i`: its ray moved
/// along the central differences of its neighbours' (one-sided at borders);
/// None where a neighbour is outside the valid image.
fn subpixel_rays<const N: usize>(
    rays: &CameraRays,
    i: usize,
    offsets: &[(f32, f32); N],
) -> [Option<Vec3>; N] {
    let (w, h) = (rays.width as usize, rays.height as usize);
    let (x, y) = (i % w, i / w);
    let d = |xx: usize, yy: usize| rays.dirs[yy * w + xx];
    let diff = |a: Option<Vec3>, b: Option<Vec3>, span: f32| Some((b? - a?) / span);
    let along = |lo: usize, hi: usize, at: &dyn Fn(usize) -> Option<Vec3>| {
        diff(at(lo), at(hi), (hi - lo) as f32)
    };
    let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
    let (y0, y1) = (y.saturating_sub(1), (y + 1).min(h - 1));
    let (Some(c), Some(dx), Some(dy)) = (
        d(x, y),
        (x1 > x0).then(|| along(x0, x1, &|k| d(k, y))).flatten(),
        (y1 > y0).then(|| along(y0, y1, &|k| d(x, k))).flatten(),
    ) else {
        return [None; N];
    };
    offsets.map(|(ox, oy)| Some((c + dx * ox + dy * oy).normalize()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_samples_with_the_centre_are_centred_and_spread_evenly() {
        let (sx, sy) = OFFSETS
            .iter()
            .fold((0.0, 0.0), |a, o| (a.0 + o.0, a.1 + o.1));
        assert!(sx.abs() < 1e-6 && sy.abs() < 1e-6);
        for (k, a) in OFFSETS.iter().enumerate() {
            assert!(((a.0 * a.0 + a.1 * a.1).sqrt() - 0.35).abs() < 1e-5);
            let b = OFFSETS[(k + 1) % 3];
            // 120 degrees apart on the circle: chord 0.35 sqrt(3)
            let chord = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
            assert!((chord - 0.35 * 3f32.sqrt()).abs() < 1e-5);
        }
    }

    #[test]
    fn the_micro_pixels_follow_the_sensors_super_pixel() {
        // RIG.md: top-left 90, top-right 45, bottom-left 135, bottom-right 0
        // deg, rows top to bottom (image y down), columns left to right
        let grid = [[90.0f32, 45.0], [135.0, 0.0]];
        for (k, angle) in crate::polar::CHANNEL_ANGLES_DEG.iter().enumerate() {
            let (row, col) = (0..4)
                .map(|q| (q / 2, q % 2))
                .find(|&(r, c)| grid[r][c] == *angle)
                .unwrap();
            // a micro-pixel is a quarter of the output pixel: centres at +-0.25
            let want = (0.5 * col as f32 - 0.25, 0.5 * row as f32 - 0.25);
            assert_eq!(POLARIZER_OFFSETS[k], want, "channel {k} ({angle} deg)");
        }
    }

    #[test]
    fn edge_pixels_are_those_differing_from_one_of_their_four_neighbours() {
        use kennel_scenes::class::Class;
        use kennel_scenes::mesh::Surface;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (w, h) = (37usize, 23usize);
        // blocks of surfaces with ranges, creases, sky and invalid pixels
        let samples: Vec<GSample> = (0..w * h)
            .map(|_| match rng.random_range(0..10) {
                0 => GSample::INVALID,
                1 => GSample::sky(Vec3::X),
                k => {
                    let surface = Surface {
                        class: Class::Building,
                        material: 0,
                        instance: (k % 3) as u16,
                    };
                    let normal = if rng.random_bool(0.2) {
                        Vec3::Y
                    } else {
                        Vec3::Z
                    };
                    let range = 10.0 * (1.0 + 0.08 * rng.random_range(0..2) as f32);
                    GSample::hit(range, Vec3::X, normal, surface)
                }
            })
            .collect();
        let g = GBuffer {
            width: w as u32,
            height: h as u32,
            origin_world_m: Vec3::ZERO,
            samples,
        };
        let s = &g.samples;
        let want: Vec<usize> = (0..w * h)
            .filter(|&i| {
                let (x, y) = (i % w, i / w);
                (x > 0 && differ(&s[i], &s[i - 1]))
                    || (x + 1 < w && differ(&s[i], &s[i + 1]))
                    || (y > 0 && differ(&s[i], &s[i - w]))
                    || (y + 1 < h && differ(&s[i], &s[i + w]))
            })
            .collect();
        let got = edge_pixels(&g);
        assert_eq!(got, want);
        assert!(
            want.len() > w * h / 4 && want.len() < w * h,
            "{}",
            want.len()
        );
    }

    #[test]
    fn subpixel_rays_interpolate_a_pinhole_exactly_to_first_order() {
        // a pinhole with focal length 100 px: pixel (u, v) looks along (u, v, 100)
        let (w, h) = (9u32, 7u32);
        let ray = |u: f32, v: f32| Vec3::new(u - 4.0, v - 3.0, 100.0).normalize();
        let rays = CameraRays {
            width: w,
            height: h,
            dirs: (0..w * h)
                .map(|i| Some(ray((i % w) as f32, (i / w) as f32)))
                .collect(),
        };
        for i in [0usize, 31, 62] {
            let (u, v) = ((i % w as usize) as f32, (i / w as usize) as f32);
            for (d, (ox, oy)) in subpixel_rays(&rays, i, &OFFSETS).iter().zip(OFFSETS) {
                let want = ray(u + ox, v + oy);
                assert!(d.unwrap().angle_between(want) < 1e-5, "{i}");
            }
            let quadrants = subpixel_rays(&rays, i, &POLARIZER_OFFSETS);
            for (d, (ox, oy)) in quadrants.iter().zip(POLARIZER_OFFSETS) {
                let want = ray(u + ox, v + oy);
                assert!(d.unwrap().angle_between(want) < 1e-5, "{i}");
            }
        }
    }
}
