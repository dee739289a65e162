//! Occlusion towards the sun by the static scene, from a grid across the
//! sun's rays.
//!
//! Every sun shadow ray of a scene has the same direction, so seen along it
//! the ray is a point: projected onto the plane across the sun (axes u, v;
//! w towards the sun) a triangle blocks the ray from p exactly when its
//! projection contains p's and its plane lies sunward of p there. The grid
//! keeps, per square cell of that plane, the triangles whose projections
//! overlap the cell (a separating-axis test), each with the highest w it
//! reaches inside the cell, sorted from the highest down. A query tests the
//! cell's triangles until one blocks or the next cannot reach above p: on
//! open ground that is the first entry, where a BVH ray walks the whole
//! scene towards the sun. Triangles seen edge-on (no projected area) cannot
//! block a ray parallel to them and are left out, as the BVH's determinant
//! test leaves them out.
//!
//! The grid is built once per scene on the first sun query, on one thread
//! (a rayon job waiting inside the scene's `OnceLock` could otherwise run
//! another frame's query of the same lock).

use glam::{Vec2, Vec3};

/// Side of a grid cell (m). Measured on the urban street and the forest: a
/// query at a surface point visits 3.3 / 2.4 entries at 0.25 m (2.8 / 4.6
/// entries per cell), 4.2 / 2.9 at 0.35 m and 5.5 / 3.8 at 0.5 m, and
/// 0.25 m was the fastest of the three (`cargo bench -p kennel-scenes`).
pub const CELL_M: f32 = 0.25;
/// A triangle counts as reaching above a point from this much higher (m):
/// the BVH's any-hit rays start at t = 1e-6.
const T_MIN_M: f32 = 1e-6;
/// Projected doubled areas below this (m^2) are edge-on triangles.
const MIN_AREA2_M2: f32 = 1e-10;
/// Slack (m) for rounding in the cell overlap test and the cell's top.
const SLACK_M: f32 = 1e-4;

/// One triangle projected across the sun's rays.
#[derive(Clone, Copy, Debug)]
struct Projected {
    /// Corners in (u, v), counter-clockwise (reordered if need be).
    p: [Vec2; 3],
    /// w along the triangle's plane: w(q) = w0 + grad . (q - p[0]).
    w0: f32,
    grad: Vec2,
}

impl Projected {
    /// True when (u, v) lies inside or on the edges.
    #[inline]
    fn contains(&self, q: Vec2) -> bool {
        let edge = |a: Vec2, b: Vec2| (b - a).perp_dot(q - a) >= 0.0;
        edge(self.p[0], self.p[1]) && edge(self.p[1], self.p[2]) && edge(self.p[2], self.p[0])
    }

    #[inline]
    fn w_at(&self, q: Vec2) -> f32 {
        self.w0 + self.grad.dot(q - self.p[0])
    }

    /// True when the cell [lo, hi] and the triangle overlap (to `SLACK_M`),
    /// given that their bounding boxes do: no edge has the whole cell outside.
    fn overlaps(&self, lo: Vec2, hi: Vec2) -> bool {
        let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
        (0..3).all(|k| {
            let (a, b) = (self.p[k], self.p[(k + 1) % 3]);
            let len = (b - a).length();
            corners
                .iter()
                .any(|&c| (b - a).perp_dot(c - a) >= -SLACK_M * len)
        })
    }
}

/// One triangle in one cell: the highest w it reaches inside the cell.
#[derive(Clone, Copy, Debug)]
struct Entry {
    top_w: f32,
    triangle: u32,
}

/// The static triangles seen along the sun's rays, cell by cell.
#[derive(Clone, Debug)]
pub struct SunGrid {
    /// The sun direction the grid was built for, as given.
    pub built_for: Vec3,
    /// Unit vector towards the sun (w) and the axes across it.
    pub sun_direction: Vec3,
    u: Vec3,
    v: Vec3,
    /// Lower corner of the grid in (u, v) and its size in cells.
    lo: Vec2,
    cells: [usize; 2],
    /// Per cell its entries: `entries[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    entries: Vec<Entry>,
    tris: Vec<Projected>,
}

impl SunGrid {
    /// The grid of `triangles` (world frame) for the sun along unit `sun_direction`.
    pub fn build(triangles: &[[Vec3; 3]], sun_direction: Vec3) -> SunGrid {
        let w = sun_direction.normalize();
        let (u, v) = w.any_orthonormal_pair();
        let uv = |p: Vec3| Vec2::new(p.dot(u), p.dot(v));
        // projected triangles with area, and their indices
        let mut tris = Vec::new();
        let mut ids = Vec::new();
        for (i, t) in triangles.iter().enumerate() {
            let mut p = t.map(uv);
            let mut wk = t.map(|x| x.dot(w));
            let area2 = (p[1] - p[0]).perp_dot(p[2] - p[0]);
            if area2.abs() < MIN_AREA2_M2 || !area2.is_finite() {
                continue;
            }
            if area2 < 0.0 {
                p.swap(1, 2);
                wk.swap(1, 2);
            }
            let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
            let (d1, d2) = (wk[1] - wk[0], wk[2] - wk[0]);
            let det = e1.perp_dot(e2);
            // grad . e1 = d1, grad . e2 = d2
            let grad = Vec2::new(d1 * e2.y - d2 * e1.y, d2 * e1.x - d1 * e2.x) / det;
            tris.push((
                Projected { p, w0: wk[0], grad },
                wk[0].max(wk[1]).max(wk[2]),
            ));
            ids.push(i as u32);
        }
        let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
        for (t, _) in &tris {
            for q in t.p {
                (lo, hi) = (lo.min(q), hi.max(q));
            }
        }
        if tris.is_empty() {
            (lo, hi) = (Vec2::ZERO, Vec2::ZERO);
        }
        let cells = [
            ((hi.x - lo.x) / CELL_M) as usize + 1,
            ((hi.y - lo.y) / CELL_M) as usize + 1,
        ];
        // (cell, entry) pairs, then grouped by cell
        let mut pairs: Vec<(u32, Entry)> = Vec::new();
        for (k, (t, top)) in tris.iter().enumerate() {
            let (bl, bh) = (
                t.p[0].min(t.p[1]).min(t.p[2]),
                t.p[0].max(t.p[1]).max(t.p[2]),
            );
            let c0 = ((bl - lo) / CELL_M).as_uvec2();
            let c1 = ((bh - lo) / CELL_M).as_uvec2();
            for cy in c0.y..=c1.y.min(cells[1] as u32 - 1) {
                for cx in c0.x..=c1.x.min(cells[0] as u32 - 1) {
                    let clo = lo + Vec2::new(cx as f32, cy as f32) * CELL_M;
                    let chi = clo + Vec2::splat(CELL_M);
                    if !t.overlaps(clo - SLACK_M, chi + SLACK_M) {
                        continue;
                    }
                    // the plane is highest at a corner of the cell; the
                    // triangle no higher than its highest corner
                    let corner_top = [clo, Vec2::new(chi.x, clo.y), chi, Vec2::new(clo.x, chi.y)]
                        .map(|c| t.w_at(c))
                        .into_iter()
                        .fold(f32::MIN, f32::max);
                    let top_w = corner_top.min(*top) + SLACK_M;
                    pairs.push((
                        cy * cells[0] as u32 + cx,
                        Entry {
                            top_w,
                            triangle: k as u32,
                        },
                    ));
                }
            }
        }
        // grouped by cell (a counting sort), then each cell's entries
        // highest first (ties by triangle)
        let n_cells = cells[0] * cells[1];
        let mut starts = vec![0u32; n_cells + 1];
        for (c, _) in &pairs {
            starts[*c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            starts[c + 1] += starts[c];
        }
        let mut next = starts.clone();
        let mut entries = vec![
            Entry {
                top_w: 0.0,
                triangle: 0
            };
            pairs.len()
        ];
        for (c, e) in pairs {
            entries[next[c as usize] as usize] = e;
            next[c as usize] += 1;
        }
        for c in 0..n_cells {
            entries[starts[c] as usize..starts[c + 1] as usize].sort_unstable_by(|a, b| {
                b.top_w
                    .total_cmp(&a.top_w)
                    .then(a.triangle.cmp(&b.triangle))
            });
        }
        SunGrid {
            built_for: sun_direction,
            sun_direction: w,
            u,
            v,
            lo,
            cells,
            starts,
            entries,
            tris: tris.into_iter().map(|(t, _)| t).collect(),
        }
    }

    /// True when a static triangle blocks the ray from `origin_m` towards
    /// the sun within (1e-6, `max_range_m`) metres.
    pub fn occluded(&self, origin_m: Vec3, max_range_m: f32) -> bool {
        let q = Vec2::new(origin_m.dot(self.u), origin_m.dot(self.v));
        let w = origin_m.dot(self.sun_direction);
        let c = (q - self.lo) / CELL_M;
        if !(c.x >= 0.0 && c.y >= 0.0) {
            return false;
        }
        let (cx, cy) = (c.x as usize, c.y as usize);
        if cx >= self.cells[0] || cy >= self.cells[1] {
            return false;
        }
        let cell = cy * self.cells[0] + cx;
        let range = self.starts[cell] as usize..self.starts[cell + 1] as usize;
        for e in &self.entries[range] {
            if e.top_w <= w + T_MIN_M {
                return false;
            }
            let t = &self.tris[e.triangle as usize];
            if t.contains(q) {
                let along = t.w_at(q) - w;
                if along > T_MIN_M && along < max_range_m {
                    return true;
                }
            }
        }
        false
    }

    /// Cell-triangle entries (memory and build figures).
    pub fn entries(&self) -> usize {
        self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::TriangleBvh;
    use rand::{Rng, SeedableRng};

    fn sun() -> Vec3 {
        let e = 50f32.to_radians();
        Vec3::new(e.cos() * 0.6f32.cos(), e.cos() * 0.6f32.sin(), e.sin())
    }

    #[test]
    fn a_roof_shades_the_ground_under_it_towards_the_sun_only() {
        // a 2 x 2 m horizontal square at z = 3 over (0..2, 0..2)
        let roof = [
            [
                Vec3::new(0.0, 0.0, 3.0),
                Vec3::new(2.0, 0.0, 3.0),
                Vec3::new(2.0, 2.0, 3.0),
            ],
            [
                Vec3::new(0.0, 0.0, 3.0),
                Vec3::new(2.0, 2.0, 3.0),
                Vec3::new(0.0, 2.0, 3.0),
            ],
        ];
        let s = sun();
        let g = SunGrid::build(&roof, s);
        // the roof's centre seen from the ground along the sun
        let centre = Vec3::new(1.0, 1.0, 3.0);
        let ground = centre - s * (3.0 / s.z);
        assert!(g.occluded(ground, 400.0));
        // the range limit: the roof is 3 / sin(50 deg) = 3.92 m away
        assert!(!g.occluded(ground, 3.9));
        assert!(g.occluded(ground, 3.95));
        // above the roof, beside its shadow, and the roof's own top
        assert!(!g.occluded(centre + Vec3::Z, 400.0));
        assert!(!g.occluded(ground + Vec3::new(5.0, 0.0, 0.0), 400.0));
        assert!(!g.occluded(centre + Vec3::Z * 2e-3, 400.0));
        // a point right under the roof and the sun straight behind the roof
        assert!(g.occluded(centre - Vec3::Z * 2e-3, 400.0));
    }

    #[test]
    fn a_scene_whose_sun_moves_after_the_first_query_still_answers_for_the_new_sun() {
        use crate::{Lighting, Scene, SceneType};
        let mut scene = Scene::generate(SceneType::Campus, Lighting::Day, 1).unwrap();
        let r = scene.corridor_point_m(-7.5);
        let p = Vec3::new(r.x, r.y, scene.ground_height_m(r.x, r.y, 2.0) + 0.01);
        let _ = scene.occluded_towards_sun(p, 400.0);
        // the sun straight below the ground: every ground point is blocked
        scene.lighting.sun_direction = Vec3::NEG_Z;
        assert!(scene.occluded_towards_sun(p, 400.0));
        assert_eq!(
            scene.occluded_towards_sun(p + Vec3::Z * 3.0, 400.0),
            scene.occluded_ray(p + Vec3::Z * 3.0, Vec3::NEG_Z, 400.0)
        );
    }

    #[test]
    fn the_grid_agrees_with_the_bvh_on_random_triangles_and_rays() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut p = |s: f32, z: f32| {
            Vec3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(0.0..z),
            )
        };
        // 3000 small and large triangles in a 40 m box
        let tris: Vec<[Vec3; 3]> = (0..3000)
            .map(|k| {
                let a = p(20.0, 8.0);
                let size = if k % 10 == 0 { 6.0 } else { 0.8 };
                [
                    a,
                    a + p(size, size) - Vec3::splat(size / 2.0),
                    a + p(size, size) - Vec3::splat(size / 2.0),
                ]
            })
            .collect();
        let s = sun();
        let g = SunGrid::build(&tris, s);
        let bvh = TriangleBvh::build(&tris);
        let (mut same, mut blocked, n) = (0, 0, 100_000);
        for _ in 0..n {
            let o = p(22.0, 9.0);
            let want = bvh.occluded(o, s, 400.0);
            blocked += usize::from(want);
            same += usize::from(g.occluded(o, 400.0) == want);
        }
        // both sides happen often; they differ at most on edges hit to float rounding
        assert!(blocked > n / 10 && blocked < n * 9 / 10, "{blocked}");
        assert!(same >= n - 2, "{} of {n} differ", n - same);
    }

    #[test]
    fn on_generated_scenes_the_grid_agrees_with_the_bvh_at_surface_points() {
        use crate::{Lighting, Scene, SceneType};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for t in SceneType::ALL {
            let scene = Scene::generate(t, Lighting::Day, 2).unwrap();
            let sun = scene.lighting.sun_direction;
            let (mut n, mut same, mut blocked) = (0usize, 0usize, 0usize);
            // surface points seen from the route, lifted 2 mm off their surface
            // as the renderer's shadow rays start
            for k in 0..4000 {
                let r = scene.route_m[k % scene.route_m.len()];
                let o = Vec3::new(r.x, r.y, scene.ground_height_m(r.x, r.y, 2.0) + 0.6);
                let az = rng.random_range(0.0..std::f32::consts::TAU);
                let el = rng.random_range(-0.6f32..0.8);
                let d = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                let Some(hit) = scene.cast_ray(o, d, 80.0) else {
                    continue;
                };
                let p = hit.point_m + hit.normal * 2e-3;
                let want = scene.occluded_ray(p, sun, 400.0);
                n += 1;
                blocked += usize::from(want);
                same += usize::from(scene.occluded_towards_sun(p, 400.0) == want);
            }
            assert!(
                n > 1000 && blocked > n / 20,
                "{t}: {blocked} of {n} blocked"
            );
            eprintln!("{t}: {} of {n} differ, {blocked} blocked", n - same);
            // rounding at triangle edges may flip a point now and then
            assert!(n - same <= 2, "{t}: {} of {n} differ", n - same);
        }
    }
}
