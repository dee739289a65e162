//! One camera ray against what the visibility views saw: exact hits with
//! the triangles seen around the ray's texel.
//!
//! The ray crosses its texel off the centre, so near a silhouette or an
//! edge between triangles it may see a neighbour's triangle. Where all nine
//! texels around see one triangle, the ray's point lies inside the square
//! of the outer texel centres (it is within half a texel of the middle
//! one), which that triangle covers, being convex: only its plane is
//! intersected, from a plane made once per triangle. Where two triangles
//! are seen, both are intersected exactly (Moller-Trumbore) and the nearer
//! hit kept; with three or more (small triangles a texel centre may miss)
//! or a gap finer than a texel the ray is cast against the BVH.
//!
//! The anti-aliasing's sub-pixel rays (`FrameVisibility::sample`) lean on
//! the views further: where the nine see three or more triangles, the 2 x 2
//! texels whose centres surround the ray's crossing decide, their one or
//! two triangles intersected exactly and the nearer hit kept; only when
//! those four see more, or the ray hits none of them, is it cast. That
//! leaves a sub-pixel ray another surface than the ray caster's a little
//! more often (full resolution, the edge pixels' sub-pixel rays: campus
//! 2.1 against 1.3 %, urban street 2.0 / 1.0, forest 1.6 / 0.6), a quarter
//! of an edge pixel's colour, for 44 % fewer of a frame's BVH casts; the
//! pixel rays, whose labels are the ground truth, keep the stricter rule
//! and their bytes.

use crate::gbuffer::{
    cast_sample, pooled_samples, CameraRays, GBuffer, GSample, MAX_CAMERA_RANGE_M,
};
use crate::views::{TexelRef, ViewPlan};
use glam::{Affine3A, Vec3};
use kennel_scenes::mesh::Surface;
use kennel_scenes::world::WorldAt;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Below this |cosine| between a ray and a triangle's normal, the plane's
/// range is left to the exact triangle test (1e-4: within 0.006 degrees of
/// grazing).
const GRAZING_COS: f32 = 1e-4;

/// A triangle's plane: the unit normal of (b - a) x (c - a), as the hit
/// normal is defined, and the offset n . a (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TrianglePlane {
    pub normal: Vec3,
    pub offset_m: f32,
}

impl TrianglePlane {
    /// The plane of triangle (a, b, c); NaN for a triangle without area.
    pub fn of([a, b, c]: [Vec3; 3]) -> TrianglePlane {
        let normal = (b - a).cross(c - a).normalize();
        TrianglePlane {
            normal,
            offset_m: normal.dot(a),
        }
    }

    /// Range (m) along the unit ray `dir` from `origin` to the plane; None
    /// behind the origin, for a (nearly) grazing ray and for a triangle
    /// without area.
    #[inline]
    pub fn range_m(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let cos = self.normal.dot(dir);
        // a NaN normal (no area) is refused too
        if cos.abs() < GRAZING_COS || cos.is_nan() {
            return None;
        }
        let t = (self.offset_m - self.normal.dot(origin)) / cos;
        (t > 0.0 && t.is_finite()).then_some(t)
    }
}

/// The planes of a scene's static triangles, by triangle index (made once
/// per scene by each rasterizer).
pub(crate) fn static_planes(scene: &kennel_scenes::Scene) -> Arc<[TrianglePlane]> {
    (0..scene.mesh.triangles.len())
        .into_par_iter()
        .map(|i| TrianglePlane::of(scene.mesh.triangle_m(i)))
        .collect::<Vec<_>>()
        .into()
}

/// What a camera's views saw in one frame: per view the triangle id + 1 of
/// each texel, and the actors' triangles (world frame) that the ids above the
/// static scene's count refer to, with the planes of both.
pub(crate) struct Visibility {
    pub ids: Vec<Vec<u32>>,
    pub actors: Vec<([Vec3; 3], Surface)>,
    /// The static triangles' planes, by triangle index (made once per scene).
    pub static_planes: Arc<[TrianglePlane]>,
    pub actor_planes: Vec<TrianglePlane>,
}

impl Visibility {
    pub fn new(
        ids: Vec<Vec<u32>>,
        actors: Vec<([Vec3; 3], Surface)>,
        static_planes: Arc<[TrianglePlane]>,
    ) -> Visibility {
        let actor_planes = actors.iter().map(|a| TrianglePlane::of(a.0)).collect();
        Visibility {
            ids,
            actors,
            static_planes,
            actor_planes,
        }
    }
}

/// The ids of the 3 x 3 texels around texel (`x`, `y`) of a `width` x
/// `height` view, summed up by [`distinct`] around the middle one (the
/// first other in row-major order). Coordinates are clamped at the
/// borders, which only repeats texels.
fn neighbourhood(ids: &[u32], width: u32, height: u32, x: u32, y: u32) -> Neighbourhood {
    let (w, x, y) = (width as usize, x as usize, y as usize);
    let cols = [x.saturating_sub(1), x, (x + 1).min(w - 1)];
    let rows = [y.saturating_sub(1), y, (y + 1).min(height as usize - 1)];
    let around: [u32; 9] = std::array::from_fn(|k| ids[rows[k / 3] * w + cols[k % 3]]);
    distinct(around, 4)
}

/// The ids of the 2 x 2 texels whose centres surround a ray's crossing of
/// texel `t` of a `width` x `height` view (at the borders the block is
/// clamped, which only repeats texels), summed up by [`distinct`] around
/// the texel's own.
fn cell(ids: &[u32], width: u32, height: u32, t: TexelRef) -> Neighbourhood {
    let (w, h, x, y) = (width as usize, height as usize, t.x as usize, t.y as usize);
    let x1 = match t.quadrant & 1 {
        0 => x.saturating_sub(1),
        _ => (x + 1).min(w - 1),
    };
    let y1 = match t.quadrant & 2 {
        0 => y.saturating_sub(1),
        _ => (y + 1).min(h - 1),
    };
    distinct(
        [
            ids[y * w + x],
            ids[y * w + x1],
            ids[y1 * w + x],
            ids[y1 * w + x1],
        ],
        0,
    )
}

/// Texel `own`'s id among `around`, the first other one if any, and
/// whether there are more than two distinct ids. The block is compared as
/// a whole into a mask of the ids that differ from its own: one branch on
/// a uniform block (most texels), where a scan branched on every id and
/// mispredicted on every edge.
#[inline(always)]
fn distinct<const N: usize>(around: [u32; N], own: usize) -> Neighbourhood {
    let own = around[own];
    let differs = (0..N).fold(0u32, |m, k| m | u32::from(around[k] != own) << k);
    if differs == 0 {
        return Neighbourhood {
            own,
            other: None,
            more: false,
        };
    }
    let other = around[differs.trailing_zeros() as usize];
    let more = around.iter().any(|&id| id != own && id != other);
    Neighbourhood {
        own,
        other: Some(other),
        more,
    }
}

/// What a block of texels saw (ids: triangle + 1, 0 for sky).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Neighbourhood {
    /// The texel's own (the ray's, or the block's middle).
    own: u32,
    /// The first other id, if any.
    other: Option<u32>,
    /// More than two distinct ids.
    more: bool,
}

/// Range (m) along a unit ray to its hit inside a triangle (Moller-Trumbore),
/// None when it misses or grazes.
fn ray_triangle_m(origin: Vec3, dir: Vec3, [a, b, c]: [Vec3; 3]) -> Option<f32> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 * e1.length_squared().max(e2.length_squared()) {
        return None;
    }
    let s = origin - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = dir.dot(q) / det;
    let t = e2.dot(q) / det;
    let tol = 1e-5;
    (u >= -tol && v >= -tol && u + v <= 1.0 + tol && t > 0.0 && t.is_finite()).then_some(t)
}

/// The sample of one ray (world-frame origin and unit direction) that
/// crosses texel `lookup` of `plan`'s views (see the module's notes;
/// `cells`: by the sub-pixel rays' rule); the rays cast against the BVH are
/// counted in `cpu_rays`.
pub(crate) fn resolve(
    world: &WorldAt,
    vis: &Visibility,
    plan: &ViewPlan,
    (origin, dir_world): (Vec3, Vec3),
    lookup: Option<TexelRef>,
    cells: bool,
    cpu_rays: &AtomicUsize,
) -> GSample {
    let mesh = &world.scene.mesh;
    let n_static = mesh.triangles.len();
    let cast = || {
        cpu_rays.fetch_add(1, Ordering::Relaxed);
        cast_sample(world, origin, dir_world)
    };
    let Some(t) = lookup else {
        return cast();
    };
    let (view_ids, v) = (&vis.ids[t.view as usize], &plan.views[t.view as usize]);
    let (x, y) = (u32::from(t.x), u32::from(t.y));
    let around = neighbourhood(view_ids, v.width, v.height, x, y);
    let (mut own, mut other) = (around.own, around.other);
    // the nine texels' one or two triangles: the plane or the exact tests,
    // sky where all nine see sky; else (sub-pixel rays) the surrounding
    // four's, tested exactly
    let nine = !around.more;
    if around.more {
        if !cells {
            return cast();
        }
        let four = cell(view_ids, v.width, v.height, t);
        if four.more {
            return cast();
        }
        (own, other) = (four.own, four.other);
    }
    let plane = |id: u32| {
        let t = id as usize - 1;
        match t < n_static {
            true => (vis.static_planes[t], mesh.surfaces[t]),
            false => (vis.actor_planes[t - n_static], vis.actors[t - n_static].1),
        }
    };
    // the sample of a hit at range t on triangle `id`, with the static
    // triangles' shading normal (`Scene::shading_normal`, as the ray caster)
    let hit = |t: f32, id: u32| hit_sample(world, vis, (origin, dir_world), t, id);
    if nine && own != 0 && other.is_none() {
        let (p, _) = plane(own);
        if let Some(t) = p.range_m(origin, dir_world) {
            return hit(t, own);
        }
    }
    let corners = |id: u32| {
        let t = id as usize - 1;
        match t < n_static {
            true => mesh.triangle_m(t),
            false => vis.actors[t - n_static].0,
        }
    };
    let mut best: Option<(f32, u32)> = None;
    for id in std::iter::once(own).chain(other) {
        if id == 0 {
            continue;
        }
        if let Some(t) = ray_triangle_m(origin, dir_world, corners(id)) {
            if best.is_none_or(|b| t < b.0) {
                best = Some((t, id));
            }
        }
    }
    match best {
        Some((t, id)) => hit(t, id),
        // no neighbour's triangle is on the ray: sky when every texel
        // around is sky, else a silhouette or a gap: exactly
        None if nine && own == 0 && other.is_none() => GSample::sky(dir_world),
        None => cast(),
    }
}

/// The sample of a ray (world-frame origin and unit direction) that hits
/// triangle `id` (views' id: static triangles first, then the actors) at
/// range `t`, with the static triangles' shading normal.
#[inline(always)]
fn hit_sample(
    world: &WorldAt,
    vis: &Visibility,
    (origin, dir_world): (Vec3, Vec3),
    t: f32,
    id: u32,
) -> GSample {
    if t > MAX_CAMERA_RANGE_M {
        return GSample::sky(dir_world);
    }
    let n_static = world.scene.mesh.triangles.len();
    let tri = id as usize - 1;
    let (normal, surface) = match tri < n_static {
        true => (
            vis.static_planes[tri].normal,
            world.scene.mesh.surfaces[tri],
        ),
        false => (
            vis.actor_planes[tri - n_static].normal,
            vis.actors[tri - n_static].1,
        ),
    };
    let n = if normal.dot(dir_world) > 0.0 {
        -normal
    } else {
        normal
    };
    let n = match tri < n_static {
        true => world.scene.shading_normal(tri, origin + dir_world * t, n),
        false => n,
    };
    GSample::hit(t, dir_world, n, surface)
}

/// The G-buffer of `rays` at `world_from_camera` from the views' ids in
/// `vis` (of `plan`, planned from `rays`), what they saw kept for more rays,
/// and how many rays were cast against the BVH.
pub(crate) fn resolve_all<'a, 'w>(
    plan: &'a ViewPlan,
    vis: Visibility,
    world: &'a WorldAt<'w>,
    world_from_camera: &Affine3A,
    rays: &CameraRays,
) -> (GBuffer, FrameVisibility<'a, 'w>, usize) {
    let origin = Vec3::from(world_from_camera.translation);
    let cpu_rays = AtomicUsize::new(0);
    let samples = pooled_samples(
        rays.dirs
            .par_iter()
            .zip(&plan.lookup)
            .with_min_len(1024)
            .map(|(d, l)| match d {
                None => GSample::INVALID,
                Some(d) => {
                    let dir_world = world_from_camera.transform_vector3(*d).normalize();
                    resolve(world, &vis, plan, (origin, dir_world), *l, false, &cpu_rays)
                }
            }),
    );
    let g = GBuffer {
        width: rays.width,
        height: rays.height,
        origin_world_m: origin,
        samples,
    };
    let frame = FrameVisibility {
        plan,
        world,
        world_from_camera: *world_from_camera,
        vis,
    };
    (g, frame, cpu_rays.into_inner())
}

/// What a camera's views saw in one frame, to resolve further rays of it.
pub struct FrameVisibility<'a, 'w> {
    plan: &'a ViewPlan,
    world: &'a WorldAt<'w>,
    world_from_camera: Affine3A,
    vis: Visibility,
}

impl std::fmt::Debug for FrameVisibility<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameVisibility")
            .field("views", &self.vis.ids.len())
            .field("actor_triangles", &self.vis.actors.len())
            .field("t_s", &self.world.t_s)
            .finish()
    }
}

impl FrameVisibility<'_, '_> {
    /// The sample of the camera-frame ray `dir` near pixel `pixel`'s own
    /// ray: resolved in the texels of the pixel's view as the pixel's ray
    /// is, or cast against the BVH where it leaves that view.
    pub fn sample(&self, pixel: usize, dir: Vec3) -> GSample {
        let plan = self.plan;
        let lookup = plan.lookup[pixel].and_then(|t| {
            let v = &plan.views[t.view as usize];
            plan.texel_ref(t.view, v.camera_from_view.transpose() * dir)
        });
        let origin = Vec3::from(self.world_from_camera.translation);
        let dir_world = self.world_from_camera.transform_vector3(dir).normalize();
        let uncounted = AtomicUsize::new(0);
        resolve(
            self.world,
            &self.vis,
            plan,
            (origin, dir_world),
            lookup,
            true,
            &uncounted,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_neighbourhood_finds_own_other_and_more_as_a_scan_does() {
        // the reference: scan the clamped 3 x 3 block in row-major order
        let scan = |ids: &[u32], w: usize, h: usize, i: usize| {
            let (x, y) = (i % w, i / w);
            let own = ids[i];
            let (mut other, mut more) = (None, false);
            for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let id = ids[yy * w + xx];
                    match other {
                        _ if id == own => {}
                        None => other = Some(id),
                        Some(o) if o != id => more = true,
                        _ => {}
                    }
                }
            }
            (own, other, more)
        };
        let (w, h) = (7usize, 5usize);
        // ids 0..3 in a pattern with uniform areas, two-id edges and corners
        let ids: Vec<u32> = (0..w * h)
            .map(|i| ((i % w) / 3 + (i / w) / 2 * 2) as u32 % 4)
            .collect();
        let (mut twos, mut mores) = (0, 0);
        for i in 0..w * h {
            let (x, y) = ((i % w) as u32, (i / w) as u32);
            let n = neighbourhood(&ids, w as u32, h as u32, x, y);
            let got = (n.own, n.other, n.more);
            assert_eq!(got, scan(&ids, w, h, i), "texel {i}");
            twos += usize::from(got.1.is_some());
            mores += usize::from(got.2);
        }
        // the pattern has all three cases
        assert!(twos > 0 && mores > 0 && twos < w * h);
        // one texel: only itself
        let one = neighbourhood(&[5], 1, 1, 0, 0);
        assert_eq!((one.own, one.other, one.more), (5, None, false));
    }

    #[test]
    fn the_cell_holds_the_four_texels_around_the_crossing() {
        // the reference: the block of the texel and its neighbours towards
        // the quadrant's sides, clamped, its distinct ids in row-major order
        let reference = |ids: &[u32], w: usize, h: usize, t: TexelRef| {
            let (x, y) = (t.x as i64, t.y as i64);
            let (dx, dy) = (
                if t.quadrant & 1 != 0 { 1 } else { -1 },
                if t.quadrant & 2 != 0 { 1 } else { -1 },
            );
            let mut seen: Vec<u32> = Vec::new();
            for yy in [y, y + dy] {
                for xx in [x, x + dx] {
                    let (cx, cy) = (xx.clamp(0, w as i64 - 1), yy.clamp(0, h as i64 - 1));
                    let id = ids[cy as usize * w + cx as usize];
                    if !seen.contains(&id) {
                        seen.push(id);
                    }
                }
            }
            Neighbourhood {
                own: seen[0],
                other: seen.get(1).copied(),
                more: seen.len() > 2,
            }
        };
        let (w, h) = (7usize, 5usize);
        let ids: Vec<u32> = (0..w * h)
            .map(|i| ((i % w) / 2 + (i / w) / 2 * 3) as u32 % 5)
            .collect();
        let (mut ones, mut twos, mut mores) = (0, 0, 0);
        for i in 0..w * h {
            for quadrant in 0..4u8 {
                let t = TexelRef {
                    view: 0,
                    x: (i % w) as u16,
                    y: (i / w) as u16,
                    quadrant,
                };
                let got = cell(&ids, w as u32, h as u32, t);
                let want = reference(&ids, w, h, t);
                // the reference's first other id is the block's first in
                // row-major order, as the mask's; past two ids only `more` counts
                assert_eq!(got.more, want.more, "texel {i} quadrant {quadrant}");
                if !want.more {
                    assert_eq!(got, want, "texel {i} quadrant {quadrant}");
                }
                match (got.more, got.other) {
                    (false, None) => ones += 1,
                    (false, Some(_)) => twos += 1,
                    (true, _) => mores += 1,
                }
            }
        }
        // the pattern has all three cases
        assert!(ones > 0 && twos > 0 && mores > 0, "{ones} {twos} {mores}");
    }

    /// Moller-Trumbore in f64: the reference range.
    fn exact_range_f64(origin: Vec3, dir: Vec3, [a, b, c]: [Vec3; 3]) -> f64 {
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let q = (o - a).cross(e1);
        e2.dot(q) / e1.dot(p)
    }

    #[test]
    fn the_plane_range_is_as_accurate_as_the_exact_triangle_test() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut v = |s: f32| {
            Vec3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let (mut worst_plane, mut worst_exact, mut refused) = (0f64, 0f64, 0);
        let (mut far_plane, mut far_exact) = (0f64, 0f64);
        for _ in 0..20_000 {
            let tri = [v(60.0), v(60.0), v(60.0)];
            let origin = v(5.0);
            // a point inside, by barycentric weights away from the edges
            let (u, w) = (0.1 + 0.4 * v(1.0).x.abs(), 0.1 + 0.4 * v(1.0).y.abs());
            let p = tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * w;
            let dir = (p - origin).normalize();
            let truth = exact_range_f64(origin, dir, tri);
            let Some(plane) = TrianglePlane::of(tri).range_m(origin, dir) else {
                // only grazing rays are refused
                let n = TrianglePlane::of(tri).normal;
                assert!(n.dot(dir).abs() < GRAZING_COS, "{tri:?} {origin} {dir}");
                refused += 1;
                continue;
            };
            let exact = ray_triangle_m(origin, dir, tri).expect("inside");
            let (e_plane, e_exact) = ((plane as f64 - truth).abs(), (exact as f64 - truth).abs());
            // away from grazing both are within float rounding of the truth
            let cos = TrianglePlane::of(tri).normal.dot(dir).abs();
            if cos > 0.1 {
                far_plane = far_plane.max(e_plane);
                far_exact = far_exact.max(e_exact);
            }
            worst_plane = worst_plane.max(e_plane);
            worst_exact = worst_exact.max(e_exact);
        }
        // away from grazing both are within 0.2 mm in a 60 m scene; towards
        // grazing both lose digits: the plane no more than the triangle test
        assert!(far_plane < 2e-4, "{far_plane} m (exact: {far_exact} m)");
        assert!(
            far_plane <= 1.1 * far_exact,
            "{far_plane} m against {far_exact} m"
        );
        assert!(
            worst_plane <= worst_exact,
            "{worst_plane} m against {worst_exact} m"
        );
        assert!(refused < 20, "{refused} refused");
    }

    #[test]
    fn the_plane_refuses_grazing_rays_points_behind_and_degenerate_triangles() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let p = TrianglePlane::of(tri);
        assert_eq!(p.normal, Vec3::Z);
        let down = Vec3::NEG_Z;
        assert_eq!(p.range_m(Vec3::new(0.2, 0.2, 3.0), down), Some(3.0));
        // behind: the plane lies against the ray
        assert_eq!(p.range_m(Vec3::new(0.2, 0.2, 3.0), -down), None);
        // parallel and nearly so
        assert_eq!(p.range_m(Vec3::new(0.2, 0.2, 3.0), Vec3::X), None);
        let grazing = Vec3::new(1.0, 0.0, -0.5 * GRAZING_COS).normalize();
        assert_eq!(p.range_m(Vec3::new(0.2, 0.2, 3.0), grazing), None);
        // no area: NaN normal
        let flat = TrianglePlane::of([Vec3::ZERO, Vec3::X, 2.0 * Vec3::X]);
        assert_eq!(flat.range_m(Vec3::new(0.2, 0.2, 3.0), down), None);
    }
}
