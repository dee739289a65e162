//! Which perspective views a camera's rays need, and where each ray lands.
//!
//! A camera's pixel rays (camera frame, fixed per camera) are split among a
//! set of view directions, each ray to the nearest: the six cube faces, or
//! a prism of eight directions 45 degrees apart around one camera axis. Each
//! view in use looks along its direction, cropped to the tangent-plane
//! bounds of its rays and sampled at least as densely as the rays are
//! (texels per radian from the rays' own spacing). Rasterizing those views
//! tells, per texel, which triangle is visible; each ray then reads the
//! texel it passes through. Of the layouts the one with the fewest texels is
//! kept: for a narrow pinhole one cube face; for the PAL's panorama (360
//! degrees around its axis, -10 to +45 degrees of elevation) the prism,
//! whose views stay near their axes (a cube's side faces stretch the
//! tangent plane up to twice at their edges).

use crate::gbuffer::CameraRays;
use glam::{Mat3, Vec3};
use kennel_scenes::float::floor_index;
use rayon::prelude::*;

/// Largest view side in texels (wgpu's default limit is 8192).
pub const MAX_VIEW_TEXELS: u32 = 8192;

/// One perspective view: looks along `axes[2]` (camera frame), image x along
/// `axes[0]`, image y (up) along `axes[1]`; covers tangent coordinates
/// u = x/z in [u0, u1], v = y/z in [v0, v1] with `width` x `height` texels,
/// row 0 at v1 (top).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// camera_from_view: its columns are the view's x, y, z axes in the camera frame.
    pub camera_from_view: Mat3,
    pub u0: f32,
    pub u1: f32,
    pub v0: f32,
    pub v1: f32,
    pub width: u32,
    pub height: u32,
}

impl View {
    /// The texel a view-frame direction passes through (None outside the view
    /// or behind it).
    pub fn texel(&self, d_view: Vec3) -> Option<(u32, u32)> {
        self.texel_quadrant(d_view).map(|(x, y, _)| (x, y))
    }

    /// [`View::texel`] and the quadrant of it the direction crosses, as
    /// [`TexelRef::quadrant`]: bit 0 right of the texel's centre (or on
    /// it), bit 1 below it.
    pub fn texel_quadrant(&self, d_view: Vec3) -> Option<(u32, u32, u8)> {
        if d_view.z <= 0.0 {
            return None;
        }
        let (u, v) = (d_view.x / d_view.z, d_view.y / d_view.z);
        let x = (u - self.u0) / (self.u1 - self.u0) * self.width as f32;
        let y = (self.v1 - v) / (self.v1 - self.v0) * self.height as f32;
        // the floors without libm's `floorf` (twice per sub-pixel sample)
        let (tx, ty) = (floor_index(x, self.width)?, floor_index(y, self.height)?);
        // texel t's centre is at t + 0.5
        let (right, below) = (x >= tx as f32 + 0.5, y >= ty as f32 + 0.5);
        Some((tx, ty, u8::from(right) | u8::from(below) << 1))
    }
}

/// A texel of a plan's views: the view's index and the texel's column and
/// row, kept apart so that reading the texels around it needs no division.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TexelRef {
    pub view: u16,
    pub x: u16,
    pub y: u16,
    /// The quadrant of the texel the ray crosses: bit 0 right of its
    /// centre, bit 1 below it (the 2 x 2 texels whose centres surround the
    /// crossing are this one and its neighbours towards those sides).
    pub quadrant: u8,
}

/// The views of one camera and, per ray, the texel it reads.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewPlan {
    pub views: Vec<View>,
    /// Per ray of the camera, `None` for invalid pixels.
    pub lookup: Vec<Option<TexelRef>>,
}

impl ViewPlan {
    /// The texel of view `view` that the view-frame direction `d_view` passes through.
    pub fn texel_ref(&self, view: u16, d_view: Vec3) -> Option<TexelRef> {
        let (x, y, quadrant) = self.views[view as usize].texel_quadrant(d_view)?;
        Some(TexelRef {
            view,
            x: x as u16,
            y: y as u16,
            quadrant,
        })
    }
}

/// Texels a view may have along each side: its columns and rows are u16.
const MAX_VIEW_SIDE: u32 = u16::MAX as u32;

/// The six face frames: (x, y, z) axes in the camera frame, right-handed.
fn face_axes(face: usize) -> Mat3 {
    let (x, y, z) = match face {
        0 => (Vec3::NEG_Z, Vec3::Y, Vec3::X),
        1 => (Vec3::Z, Vec3::Y, Vec3::NEG_X),
        2 => (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        3 => (Vec3::X, Vec3::Z, Vec3::NEG_Y),
        4 => (Vec3::X, Vec3::Y, Vec3::Z),
        _ => (Vec3::NEG_X, Vec3::Y, Vec3::NEG_Z),
    };
    Mat3::from_cols(x, y, z)
}

/// Sides of a prism layout.
const PRISM_SIDES: usize = 8;
/// A ray further than this tangent from its view's axis (76 degrees) makes a
/// layout unusable.
const MAX_TANGENT: f32 = 4.0;

/// The view frames of a prism of [`PRISM_SIDES`] directions around camera
/// axis `axis` (0, 1, 2: x, y, z): each looks along its direction, image y
/// along the axis.
fn prism_frames(axis: usize) -> Vec<Mat3> {
    let a = Vec3::AXES[axis];
    let (b, c) = (Vec3::AXES[(axis + 1) % 3], Vec3::AXES[(axis + 2) % 3]);
    (0..PRISM_SIDES)
        .map(|k| {
            let t = k as f32 * std::f32::consts::TAU / PRISM_SIDES as f32;
            let z = b * t.cos() + c * t.sin();
            Mat3::from_cols(a.cross(z), a, z)
        })
        .collect()
}

/// The cube's six face frames.
fn cube_frames() -> Vec<Mat3> {
    (0..6).map(face_axes).collect()
}

/// The frame whose view axis is nearest to `d` (largest cosine; the first
/// on ties). For the cube this is the face of `d`'s dominant axis.
#[inline]
fn nearest_frame(frames: &[Mat3], d: Vec3) -> usize {
    let mut best = (0, f32::MIN);
    for (k, f) in frames.iter().enumerate() {
        let c = f.z_axis.dot(d);
        if c > best.1 {
            best = (k, c);
        }
    }
    best.0
}

/// The face a direction belongs to (its dominant axis).
#[cfg(test)]
fn face_of(d: Vec3) -> usize {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        if d.x > 0.0 {
            0
        } else {
            1
        }
    } else if a.y >= a.z {
        if d.y > 0.0 {
            2
        } else {
            3
        }
    } else if d.z > 0.0 {
        4
    } else {
        5
    }
}

/// Median angle (rad) between horizontally adjacent valid rays.
fn ray_spacing_rad(rays: &CameraRays) -> f32 {
    let w = rays.width as usize;
    let mut a: Vec<f32> = rays
        .dirs
        .chunks(w)
        .flat_map(|row| {
            row.windows(2).filter_map(|p| match (p[0], p[1]) {
                (Some(x), Some(y)) => Some(x.angle_between(y)),
                _ => None,
            })
        })
        .filter(|v| *v > 0.0 && v.is_finite())
        .collect();
    if a.is_empty() {
        return 1e-3;
    }
    let mid = a.len() / 2;
    *a.select_nth_unstable_by(mid, f32::total_cmp).1
}

impl ViewPlan {
    /// Plans the views of `rays`, sampled at `oversample` texels per ray
    /// spacing: of the cube and the prisms around the three camera axes,
    /// the layout with the fewest texels, each view counting as 5 % more
    /// (its render pass and read-back, and the seams where a ray's
    /// neighbourhood leaves its view). A pinhole keeps its one cube face
    /// (a three-view prism would save 2-3 % of its texels).
    pub fn new(rays: &CameraRays, oversample: f32) -> ViewPlan {
        let texels_per_rad = oversample / ray_spacing_rad(rays);
        let cost = |p: &ViewPlan| p.texels() * (20 + p.views.len() as u64);
        let layouts: Vec<Vec<Mat3>> = std::iter::once(cube_frames())
            .chain((0..3).map(prism_frames))
            .collect();
        layouts
            .par_iter()
            .filter_map(|frames| ViewPlan::with_frames(rays, frames, texels_per_rad))
            .collect::<Vec<_>>()
            .into_iter()
            .min_by_key(cost)
            .expect("the cube fits every ray")
    }

    /// The plan of `rays` over view `frames` at `texels_per_rad`; None when a
    /// ray lies more than [`MAX_TANGENT`] off its view's axis.
    fn with_frames(rays: &CameraRays, frames: &[Mat3], texels_per_rad: f32) -> Option<ViewPlan> {
        // tangent bounds and use per frame, over the rays in parallel (min
        // and max do not depend on the order)
        let empty = || {
            (
                vec![[f32::MAX, f32::MIN, f32::MAX, f32::MIN]; frames.len()],
                vec![false; frames.len()],
            )
        };
        let (bounds, used) = rays
            .dirs
            .par_chunks(8192)
            .map(|chunk| {
                let (mut bounds, mut used) = empty();
                for d in chunk.iter().flatten() {
                    let f = nearest_frame(frames, *d);
                    let v = frames[f].transpose() * *d;
                    let (u, w) = (v.x / v.z, v.y / v.z);
                    if !(v.z > 0.0 && u.abs() <= MAX_TANGENT && w.abs() <= MAX_TANGENT) {
                        return None;
                    }
                    let b = &mut bounds[f];
                    (b[0], b[1], b[2], b[3]) = (b[0].min(u), b[1].max(u), b[2].min(w), b[3].max(w));
                    used[f] = true;
                }
                Some((bounds, used))
            })
            .try_reduce(empty, |(mut b, mut u), (b2, u2)| {
                for f in 0..b.len() {
                    let (x, y) = (&mut b[f], b2[f]);
                    (x[0], x[1], x[2], x[3]) = (
                        x[0].min(y[0]),
                        x[1].max(y[1]),
                        x[2].min(y[2]),
                        x[3].max(y[3]),
                    );
                    u[f] |= u2[f];
                }
                Some((b, u))
            })?;
        let mut views = Vec::new();
        let mut view_of_frame = vec![usize::MAX; frames.len()];
        for f in 0..frames.len() {
            if !used[f] {
                continue;
            }
            let [u0, u1, v0, v1] = bounds[f];
            // a margin of one texel keeps the extreme rays inside
            let (w, h) = (
                ((u1 - u0) * texels_per_rad).ceil() as u32 + 2,
                ((v1 - v0) * texels_per_rad).ceil() as u32 + 2,
            );
            let (w, h) = (w.clamp(2, MAX_VIEW_TEXELS), h.clamp(2, MAX_VIEW_TEXELS));
            let (mu, mv) = ((u1 - u0) / (w - 2) as f32, (v1 - v0) / (h - 2) as f32);
            view_of_frame[f] = views.len();
            views.push(View {
                camera_from_view: frames[f],
                u0: u0 - mu.max(1e-6),
                u1: u1 + mu.max(1e-6),
                v0: v0 - mv.max(1e-6),
                v1: v1 + mv.max(1e-6),
                width: w,
                height: h,
            });
        }
        assert!(
            views.len() <= usize::from(u16::MAX)
                && views
                    .iter()
                    .all(|v| v.width <= MAX_VIEW_SIDE && v.height <= MAX_VIEW_SIDE),
            "view plan beyond u16 texel references"
        );
        let mut plan = ViewPlan {
            views,
            lookup: Vec::new(),
        };
        plan.lookup = rays
            .dirs
            .par_iter()
            .with_min_len(4096)
            .map(|d| {
                d.and_then(|d| {
                    let k = view_of_frame[nearest_frame(frames, d)];
                    let v = &plan.views[k];
                    plan.texel_ref(k as u16, v.camera_from_view.transpose() * d)
                })
            })
            .collect();
        Some(plan)
    }

    /// Texels of all views.
    pub fn texels(&self) -> u64 {
        self.views
            .iter()
            .map(|v| v.width as u64 * v.height as u64)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_texel_and_its_quadrant_without_floor_are_the_floor_rule() {
        let view = View {
            camera_from_view: Mat3::IDENTITY,
            u0: -0.7,
            u1: 0.9,
            v0: -0.4,
            v1: 0.5,
            width: 37,
            height: 23,
        };
        // the rule written out: floor each coordinate, keep it inside the view
        // and the quadrant: the fractions from 0.5 on are right and below
        let by_floor = |d: Vec3| -> Option<(u32, u32, u8)> {
            if d.z <= 0.0 {
                return None;
            }
            let (u, v) = (d.x / d.z, d.y / d.z);
            let x = (u - view.u0) / (view.u1 - view.u0) * view.width as f32;
            let y = (view.v1 - v) / (view.v1 - view.v0) * view.height as f32;
            let (fx, fy) = (x.floor(), y.floor());
            let quadrant = u8::from(x - fx >= 0.5) | u8::from(y - fy >= 0.5) << 1;
            (fx >= 0.0 && fy >= 0.0 && fx < view.width as f32 && fy < view.height as f32)
                .then_some((fx as u32, fy as u32, quadrant))
        };
        let mut dirs = vec![
            Vec3::new(-0.7, 0.5, 1.0),
            Vec3::new(0.9, -0.4, 1.0),
            Vec3::new(-0.700001, 0.0, 1.0),
            Vec3::new(f32::NAN, 0.0, 1.0),
            Vec3::new(0.0, f32::INFINITY, 1.0),
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(-0.0, -0.0, 1.0),
        ];
        // a sweep across the view and past its edges, on texel borders too
        for k in 0..20_000 {
            let t = k as f32;
            dirs.push(Vec3::new(-0.8 + t * 0.0000901, 0.6 - t * 0.0000551, 1.0));
            let (i, j) = (k % 38, (k / 38) % 24);
            let u = view.u0 + (view.u1 - view.u0) * i as f32 / view.width as f32;
            let v = view.v1 - (view.v1 - view.v0) * j as f32 / view.height as f32;
            dirs.push(Vec3::new(u, v, 1.0) * (1.0 + (k % 7) as f32));
        }
        let mut quadrants = [0usize; 4];
        for d in dirs {
            let want = by_floor(d);
            assert_eq!(view.texel_quadrant(d), want, "{d}");
            assert_eq!(view.texel(d), want.map(|(x, y, _)| (x, y)), "{d}");
            if let Some((_, _, q)) = want {
                quadrants[q as usize] += 1;
            }
        }
        // the sweep crosses all four quadrants
        assert!(quadrants.iter().all(|&n| n > 1000), "{quadrants:?}");
    }

    fn fan(width: u32, height: u32, hfov_rad: f32, vfov_rad: f32) -> CameraRays {
        // a spherical grid around +x (azimuth about z, elevation)
        let mut dirs = Vec::new();
        for r in 0..height {
            for c in 0..width {
                let az = -hfov_rad / 2.0 + (c as f32 + 0.5) / width as f32 * hfov_rad;
                let el = vfov_rad / 2.0 - (r as f32 + 0.5) / height as f32 * vfov_rad;
                dirs.push(Some(Vec3::new(
                    el.cos() * az.cos(),
                    el.cos() * az.sin(),
                    el.sin(),
                )));
            }
        }
        CameraRays {
            width,
            height,
            dirs,
        }
    }

    #[test]
    fn face_frames_are_rotations_looking_along_their_axis() {
        for f in 0..6 {
            let m = face_axes(f);
            assert!((m.determinant() - 1.0).abs() < 1e-6, "{f}");
            assert_eq!(face_of(m.z_axis), f);
        }
    }

    /// Every ray of `plan` lands in its view, within one texel of the texel's centre.
    fn assert_rays_land_in_their_texels(rays: &CameraRays, plan: &ViewPlan) {
        for (d, l) in rays.dirs.iter().zip(&plan.lookup) {
            let t = l.expect("every ray has a texel");
            let v = &plan.views[t.view as usize];
            let (x, y) = (u32::from(t.x), u32::from(t.y));
            assert!(x < v.width && y < v.height);
            let u = v.u0 + (x as f32 + 0.5) / v.width as f32 * (v.u1 - v.u0);
            let w = v.v1 - (y as f32 + 0.5) / v.height as f32 * (v.v1 - v.v0);
            let centre = (v.camera_from_view * Vec3::new(u, w, 1.0)).normalize();
            let texel_rad = (v.u1 - v.u0) / v.width as f32;
            assert!(centre.angle_between(d.unwrap()) < 1.5 * texel_rad);
        }
    }

    #[test]
    fn the_nearest_cube_frame_is_the_dominant_axis_face() {
        let frames = cube_frames();
        let rays = fan(90, 60, std::f32::consts::TAU, 170f32.to_radians());
        for d in rays.dirs.iter().flatten() {
            assert_eq!(nearest_frame(&frames, *d), face_of(*d), "{d}");
        }
    }

    #[test]
    fn a_panorama_takes_the_prism_around_its_axis_with_fewer_texels_than_the_cube() {
        // a PAL-like band: 360 deg around z, elevation -10 .. +45 deg
        let (w, h) = (720u32, 110u32);
        let mut dirs = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let az = (c as f32 + 0.5) / w as f32 * std::f32::consts::TAU;
                let el = (45.0 - (r as f32 + 0.5) / h as f32 * 55.0).to_radians();
                dirs.push(Some(Vec3::new(
                    el.cos() * az.cos(),
                    el.cos() * az.sin(),
                    el.sin(),
                )));
            }
        }
        let rays = CameraRays {
            width: w,
            height: h,
            dirs,
        };
        let plan = ViewPlan::new(&rays, 1.0);
        let tpr = 1.0 / ray_spacing_rad(&rays);
        let cube = ViewPlan::with_frames(&rays, &cube_frames(), tpr).unwrap();
        assert_eq!(plan.views.len(), PRISM_SIDES);
        assert!(plan
            .views
            .iter()
            .all(|v| v.camera_from_view.y_axis == Vec3::Z));
        // measured: 0.60 of the cube's texels
        // 0.61 of the cube's texels
        assert!(
            plan.texels() * 10 < cube.texels() * 7,
            "{} vs {}",
            plan.texels(),
            cube.texels()
        );
        assert_rays_land_in_their_texels(&rays, &plan);
        // a prism around x cannot hold rays along x
        assert!(ViewPlan::with_frames(&rays, &prism_frames(0), tpr).is_none());
        for f in prism_frames(2) {
            assert!((f.determinant() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn a_panorama_on_the_cube_uses_the_side_faces_and_every_ray_lands_in_its_view() {
        let rays = fan(720, 110, std::f32::consts::TAU, 110f32.to_radians());
        let tpr = 1.0 / ray_spacing_rad(&rays);
        let plan = ViewPlan::with_frames(&rays, &cube_frames(), tpr).unwrap();
        // +-x, +-y sides and the top (elevation up to 55 deg), no bottom below -55?
        // at -55 deg the corners reach the bottom face too
        assert_eq!(plan.views.len(), 6);
        assert_rays_land_in_their_texels(&rays, &plan);
        // sampled at the rays' density: 720 rays over 360 deg are 0.5 deg apart
        // at the horizon and 0.5 cos(e) deg at elevation e; the median over the
        // rows (|e| = 27.5 deg) is 0.4435 deg, 129.2 texels per rad, so a side
        // face (its image x spans the elevation, tangents -1..1) is 2 x 129.2
        // + 2 margin texels
        let side = plan
            .views
            .iter()
            .find(|v| v.camera_from_view.z_axis == Vec3::X)
            .unwrap();
        assert_eq!(side.width, 261);
    }

    #[test]
    fn a_narrow_camera_needs_one_view_cropped_to_its_rays() {
        let rays = fan(64, 48, 40f32.to_radians(), 30f32.to_radians());
        let plan = ViewPlan::new(&rays, 1.0);
        assert_eq!(plan.views.len(), 1);
        let v = plan.views[0];
        // the +x face: image x along -z (elevation, +-15 deg), y along y (azimuth, +-20 deg)
        let (tu, tv) = (
            2.0 * 15f32.to_radians().tan(),
            2.0 * 20f32.to_radians().tan(),
        );
        assert!(v.u1 - v.u0 > tu && v.u1 - v.u0 < tu * 1.1, "{v:?}");
        assert!(v.v1 - v.v0 > tv && v.v1 - v.v0 < tv * 1.1, "{v:?}");
        assert!(plan.lookup.iter().all(|l| l.is_some()));
        // behind the view and outside it: no texel
        assert_eq!(v.texel(Vec3::new(0.0, 0.0, -1.0)), None);
        assert_eq!(v.texel(Vec3::new(5.0, 0.0, 1.0)), None);
    }
}
