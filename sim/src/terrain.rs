//! The ground the robot walks on: a height grid sampled from the scene along
//! the route, as a rapier heightfield-like triangle mesh, plus an optional
//! micro-relief (the "terrain roughness" jitter source).
//!
//! The grid covers the route's bounding box widened by `MARGIN_M`, at
//! `CELL_M` spacing, so curbs (10 cm steps) become 5 cm-wide ramps and the
//! scene types' uneven terrain is kept. The micro-relief is physics-only: it is
//! below the 0.4 m voxel and is not drawn by the sensors (documented in
//! docs/ARCHITECTURE.md).

use glam::{Quat, Vec2, Vec3};
use kennel_scenes::{rng, Scene};
use rapier3d::prelude::*;

/// Grid spacing (m).
pub const CELL_M: f32 = 0.05;
/// Margin around the route's bounding box (m).
pub const MARGIN_M: f32 = 2.5;
/// Lattice spacing of the micro-relief (m).
const RELIEF_LATTICE_M: f32 = 0.3;

/// A height grid over a rectangle of the world's x-y plane.
#[derive(Clone, Debug)]
pub struct Terrain {
    origin_m: Vec2,
    nx: usize,
    ny: usize,
    heights_m: Vec<f32>,
}

impl Terrain {
    /// A copy with the seeded micro-relief of peak `relief_m` added (the
    /// physics ground; the nominal trajectory follows the ground without it).
    pub fn with_relief(&self, relief_m: f32, seed: u64) -> Terrain {
        let mut t = self.clone();
        if relief_m > 0.0 {
            for j in 0..t.ny {
                for i in 0..t.nx {
                    let x = t.origin_m.x + i as f32 * CELL_M;
                    let y = t.origin_m.y + j as f32 * CELL_M;
                    t.heights_m[j * t.nx + i] += relief_m * relief(seed, x, y);
                }
            }
        }
        t
    }

    /// Samples the scene's ground along its route.
    pub fn from_scene(scene: &Scene) -> Terrain {
        let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
        for p in &scene.route_m {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let lo = lo - Vec2::splat(MARGIN_M);
        let hi = hi + Vec2::splat(MARGIN_M);
        let nx = ((hi.x - lo.x) / CELL_M).ceil() as usize + 1;
        let ny = ((hi.y - lo.y) / CELL_M).ceil() as usize + 1;
        // march along x on the row nearest the route so each probe starts just
        // above the ground (never above a canopy), then fan out along y
        let mut heights_m = vec![0.0; nx * ny];
        let centre_y = scene.route_m[0].y;
        let mut reference = scene.ground_height_m(lo.x, centre_y, 3.0);
        for i in 0..nx {
            let x = lo.x + i as f32 * CELL_M;
            reference = scene.ground_height_m(x, centre_y, reference + 0.6);
            for j in 0..ny {
                let y = lo.y + j as f32 * CELL_M;
                heights_m[j * nx + i] = scene.ground_height_m(x, y, reference + 0.6);
            }
        }
        Terrain {
            origin_m: lo,
            nx,
            ny,
            heights_m,
        }
    }

    /// A flat ground at height `z_m` over a square of `half_size_m` around the origin.
    pub fn flat(z_m: f32, half_size_m: f32) -> Terrain {
        let n = (2.0 * half_size_m / CELL_M).ceil() as usize + 1;
        Terrain {
            origin_m: Vec2::splat(-half_size_m),
            nx: n,
            ny: n,
            heights_m: vec![z_m; n * n],
        }
    }

    /// A grid from a height function over a rectangle (tests: slopes, curbs).
    pub fn from_fn(lo_m: Vec2, hi_m: Vec2, f: impl Fn(f32, f32) -> f32) -> Terrain {
        let nx = ((hi_m.x - lo_m.x) / CELL_M).ceil() as usize + 1;
        let ny = ((hi_m.y - lo_m.y) / CELL_M).ceil() as usize + 1;
        let mut heights_m = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                heights_m.push(f(lo_m.x + i as f32 * CELL_M, lo_m.y + j as f32 * CELL_M));
            }
        }
        Terrain {
            origin_m: lo_m,
            nx,
            ny,
            heights_m,
        }
    }

    /// Bilinear ground height (m) at (x, y); clamped at the grid's edge.
    pub fn height_m(&self, x: f32, y: f32) -> f32 {
        let u = ((x - self.origin_m.x) / CELL_M).clamp(0.0, (self.nx - 1) as f32);
        let v = ((y - self.origin_m.y) / CELL_M).clamp(0.0, (self.ny - 1) as f32);
        let (i, j) = ((u as usize).min(self.nx - 2), (v as usize).min(self.ny - 2));
        let (fu, fv) = (u - i as f32, v - j as f32);
        let at = |i: usize, j: usize| self.heights_m[j * self.nx + i];
        let a = at(i, j) + (at(i + 1, j) - at(i, j)) * fu;
        let b = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fu;
        a + (b - a) * fv
    }

    /// True when (x, y) lies on the grid.
    pub fn contains(&self, x: f32, y: f32) -> bool {
        let hi = self.origin_m + Vec2::new((self.nx - 1) as f32, (self.ny - 1) as f32) * CELL_M;
        x >= self.origin_m.x && y >= self.origin_m.y && x <= hi.x && y <= hi.y
    }

    /// The grid as a static heightfield collider. parry's heightfield is y-up
    /// with rows along its local z and columns along x, centred on its origin:
    /// a quarter turn about x maps its y to the world's z, its z to the world's -y.
    pub fn collider(&self) -> Collider {
        let (nrows, ncols) = (self.ny, self.nx);
        let mut data = vec![0.0; nrows * ncols];
        for c in 0..ncols {
            for r in 0..nrows {
                // row r sits at world y = y_max - r * cell
                data[r + c * nrows] = self.heights_m[(self.ny - 1 - r) * self.nx + c];
            }
        }
        let size = Vec2::new((ncols - 1) as f32, (nrows - 1) as f32) * CELL_M;
        let centre = self.origin_m + size * 0.5;
        ColliderBuilder::heightfield(
            Array2::new(nrows, ncols, data),
            Vec3::new(size.x, 1.0, size.y),
        )
        .position(Pose::from_parts(
            Vec3::new(centre.x, centre.y, 0.0),
            Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
        ))
        .friction(1.0)
        .collision_groups(InteractionGroups::new(
            crate::go2::GROUND_GROUP,
            crate::go2::ROBOT_GROUP,
            InteractionTestMode::And,
        ))
        .build()
    }
}

/// Seeded lattice value noise in [-1, 1], smooth between lattice points.
fn relief(seed: u64, x: f32, y: f32) -> f32 {
    let (u, v) = (x / RELIEF_LATTICE_M, y / RELIEF_LATTICE_M);
    let (i, j) = (u.floor(), v.floor());
    let (fu, fv) = (u - i, v - j);
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let at = |di: f32, dj: f32| {
        let key = rng::derive_seed(seed, &[(i + di) as i64 as u64, (j + dj) as i64 as u64]);
        2.0 * rng::hash_unit(key) - 1.0
    };
    let a = at(0.0, 0.0) + (at(1.0, 0.0) - at(0.0, 0.0)) * s(fu);
    let b = at(0.0, 1.0) + (at(1.0, 1.0) - at(0.0, 1.0)) * s(fu);
    a + (b - a) * s(fv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_heights_are_exact_on_a_plane() {
        let t = Terrain::from_fn(Vec2::new(-1.0, -1.0), Vec2::new(1.0, 1.0), |x, y| {
            0.5 * x - 0.25 * y + 1.0
        });
        for &(x, y) in &[(0.0, 0.0), (0.33, -0.71), (0.999, 0.5)] {
            let want = 0.5 * x - 0.25 * y + 1.0;
            assert!((t.height_m(x, y) - want).abs() < 1e-5);
        }
        assert!(t.contains(0.9, -0.9) && !t.contains(1.2, 0.0));
    }

    #[test]
    fn the_collider_matches_the_grid() {
        let t = Terrain::from_fn(Vec2::new(-2.0, 3.0), Vec2::new(1.0, 4.5), |x, y| {
            0.1 * x + 0.3 * y + 0.02 * (7.0 * x).sin()
        });
        let c = t.collider();
        for &(x, y) in &[(-1.9, 3.1), (0.0, 4.0), (0.77, 4.4), (-0.52, 3.33)] {
            let ray = Ray::new(Vec3::new(x, y, 5.0), Vec3::NEG_Z);
            let toi = c
                .shape()
                .cast_ray(c.position(), &ray, 10.0, true)
                .expect("a hit");
            let z = 5.0 - toi;
            // both interpolate the same grid; the triangles split cells differently
            assert!(
                (z - t.height_m(x, y)).abs() < 0.003,
                "({x}, {y}): {z} vs {}",
                t.height_m(x, y)
            );
        }
    }

    #[test]
    fn relief_is_bounded_and_seeded() {
        let mut max = 0.0f32;
        for k in 0..500 {
            let (x, y) = (k as f32 * 0.037, k as f32 * 0.011);
            let r = relief(7, x, y);
            assert!(r.abs() <= 1.0);
            max = max.max(r.abs());
            assert_eq!(r, relief(7, x, y));
        }
        assert!(max > 0.5, "the relief varies: {max}");
        assert_ne!(relief(7, 0.4, 0.4), relief(8, 0.4, 0.4));
    }
}
