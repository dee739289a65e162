//! Visibility rasterized on the CPU: the same views (`views.rs`) and
//! triangle ids as the wgpu path (`gpu/`), made in Rust, so that the exact
//! hits resolved from them (`resolve.rs`) are the same bytes on every
//! machine.
//!
//! Per view, each triangle is moved into the view's frame, clipped at the
//! near plane and projected to texel coordinates. The view is cut into
//! bands of rows, rasterized in parallel: a triangle covers the texel
//! centres on or inside its three edges (inclusive, so shared edges leave
//! no cracks), and the nearest triangle wins by 1/z (affine in the texel
//! plane), ties to the lower id. Every step is a pure function of the
//! triangles and the view, so the ids do not depend on the thread count.

use crate::gbuffer::{CameraRays, GBuffer};
use crate::gpu::scene_key;
use crate::resolve::{resolve_all, static_planes, FrameVisibility, TrianglePlane, Visibility};
use crate::views::{View, ViewPlan};
use glam::{Affine3A, Mat3, Vec3};
use kennel_scenes::mesh::Surface;
use kennel_scenes::world::WorldAt;
use kennel_scenes::Scene;
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Near plane of the views (m), as the wgpu path's.
const NEAR_M: f64 = 0.02;
/// Rows per band, the unit of parallel work.
const BAND_ROWS: usize = 16;

/// A triangle in a view's texel coordinates (x right, y down).
#[derive(Clone, Copy, Debug)]
struct ScreenTriangle {
    p: [[f64; 2]; 3],
    /// 1/z over the texel plane: a x + b y + c.
    inv_z: [f64; 3],
    /// The id written (triangle index + 1).
    id: u32,
    /// Rows it may cover, clamped to the view.
    rows: (usize, usize),
}

/// The corners of `tri` (view frame, z forward) in front of the near plane:
/// 0, 3 or 4 of them (Sutherland-Hodgman against z = NEAR_M).
fn clip_near(tri: [[f64; 3]; 3]) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(4);
    for k in 0..3 {
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let (ina, inb) = (a[2] >= NEAR_M, b[2] >= NEAR_M);
        if ina {
            out.push(a);
        }
        if ina != inb {
            let t = (NEAR_M - a[2]) / (b[2] - a[2]);
            out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, NEAR_M]);
        }
    }
    out
}

/// The screen triangles of one view-frame triangle with id `id`.
fn project(view: &View, tri: [[f64; 3]; 3], id: u32, out: &mut Vec<ScreenTriangle>) {
    if tri.iter().all(|v| v[2] < NEAR_M) {
        return;
    }
    let poly = if tri.iter().all(|v| v[2] >= NEAR_M) {
        tri.to_vec()
    } else {
        clip_near(tri)
    };
    let (w, h) = (view.width as f64, view.height as f64);
    let (u0, u1, v0, v1) = (
        view.u0 as f64,
        view.u1 as f64,
        view.v0 as f64,
        view.v1 as f64,
    );
    let screen = |c: [f64; 3]| {
        let (u, v) = (c[0] / c[2], c[1] / c[2]);
        (
            [(u - u0) / (u1 - u0) * w, (v1 - v) / (v1 - v0) * h],
            1.0 / c[2],
        )
    };
    let pts: Vec<([f64; 2], f64)> = poly.into_iter().map(screen).collect();
    for k in 1..pts.len().saturating_sub(1) {
        let (a, b, c) = (pts[0], pts[k], pts[k + 1]);
        let area2 = (b.0[0] - a.0[0]) * (c.0[1] - a.0[1]) - (b.0[1] - a.0[1]) * (c.0[0] - a.0[0]);
        if area2 == 0.0 || !area2.is_finite() {
            continue;
        }
        let ymin = a.0[1].min(b.0[1]).min(c.0[1]);
        let ymax = a.0[1].max(b.0[1]).max(c.0[1]);
        let xmin = a.0[0].min(b.0[0]).min(c.0[0]);
        let xmax = a.0[0].max(b.0[0]).max(c.0[0]);
        if ymax < 0.0 || ymin > h || xmax < 0.0 || xmin > w {
            continue;
        }
        // rows whose centres (j + 0.5) lie within [ymin, ymax]
        let r0 = (ymin - 0.5).ceil().max(0.0) as usize;
        let r1 = ((ymax - 0.5).floor() + 1.0).clamp(0.0, h) as usize;
        if r0 >= r1 {
            continue;
        }
        // 1/z = a x + b y + c through the three corners
        let (dx1, dy1, dz1) = (b.0[0] - a.0[0], b.0[1] - a.0[1], b.1 - a.1);
        let (dx2, dy2, dz2) = (c.0[0] - a.0[0], c.0[1] - a.0[1], c.1 - a.1);
        let ga = (dz1 * dy2 - dz2 * dy1) / area2;
        let gb = (dz2 * dx1 - dz1 * dx2) / area2;
        let gc = a.1 - ga * a.0[0] - gb * a.0[1];
        // counter-clockwise in (x, y) for the edge tests
        let p = if area2 > 0.0 {
            [a.0, b.0, c.0]
        } else {
            [a.0, c.0, b.0]
        };
        out.push(ScreenTriangle {
            p,
            inv_z: [ga, gb, gc],
            id,
            rows: (r0, r1),
        });
    }
}

/// The columns [first, end) of row centre `y` inside `t` (on an edge counts).
#[inline]
fn span(t: &ScreenTriangle, y: f64, width: usize) -> (usize, usize) {
    let (mut lo, mut hi) = (0.5f64, width as f64 - 0.5);
    for k in 0..3 {
        let (a, b) = (t.p[k], t.p[(k + 1) % 3]);
        // inside: (b - a) x (q - a) >= 0, linear in q.x at this y
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        // e(x) = ex (y - a.y) - ey (x - a.x) = -ey x + (ex (y - a.y) + ey a.x)
        let (slope, offset) = (-ey, ex * (y - a[1]) + ey * a[0]);
        if slope > 0.0 {
            lo = lo.max(-offset / slope);
        } else if slope < 0.0 {
            hi = hi.min(-offset / slope);
        } else if offset < 0.0 {
            return (0, 0);
        }
    }
    // NaN bounds (a degenerate edge) fail too
    if lo > hi || lo.is_nan() || hi.is_nan() {
        return (0, 0);
    }
    // texel centres i + 0.5 within [lo, hi]
    let first = (lo - 0.5).ceil().max(0.0) as usize;
    let end = ((hi - 0.5).floor() + 1.0).clamp(0.0, width as f64) as usize;
    (first, end.max(first))
}

/// Per texel of `view` (row-major) the id (index + 1) of the nearest of the
/// triangles (world frame) of `parts` taken one after the other, 0 where
/// none is; `view_from_world` maps the world into the view's frame (z
/// forward, x along image x, y up).
pub fn rasterize_view(view: &View, view_from_world: &Affine3A, parts: &[&[[Vec3; 3]]]) -> Vec<u32> {
    let m = view_from_world.matrix3.as_dmat3();
    let t = view_from_world.translation.as_dvec3();
    const CHUNK: usize = 4096;
    let mut chunks: Vec<(usize, &[[Vec3; 3]])> = Vec::new();
    let mut first = 0;
    for part in parts {
        for (c, chunk) in part.chunks(CHUNK).enumerate() {
            chunks.push((first + c * CHUNK, chunk));
        }
        first += part.len();
    }
    let screen: Vec<ScreenTriangle> = chunks
        .par_iter()
        .flat_map_iter(|(start, chunk)| {
            let mut out = Vec::new();
            for (k, tri) in chunk.iter().enumerate() {
                let v = tri.map(|p| (m * p.as_dvec3() + t).to_array());
                project(view, v, (start + k + 1) as u32, &mut out);
            }
            out
        })
        .collect();
    let (w, h) = (view.width as usize, view.height as usize);
    let bands = h.div_ceil(BAND_ROWS);
    // the triangles of each band, in id order
    let mut binned: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (k, s) in screen.iter().enumerate() {
        for b in s.rows.0 / BAND_ROWS..=(s.rows.1 - 1) / BAND_ROWS {
            binned[b].push(k as u32);
        }
    }
    let mut ids = vec![0u32; w * h];
    ids.par_chunks_mut(w * BAND_ROWS)
        .zip(binned.par_iter())
        .enumerate()
        .for_each(|(b, (out, list))| {
            let row0 = b * BAND_ROWS;
            let rows = out.len() / w;
            let mut depth = vec![0.0f64; out.len()];
            for &k in list {
                let s = &screen[k as usize];
                let (r0, r1) = (s.rows.0.max(row0), s.rows.1.min(row0 + rows));
                for r in r0..r1 {
                    let y = r as f64 + 0.5;
                    let (x0, x1) = span(s, y, w);
                    let base = (r - row0) * w;
                    let row_z = s.inv_z[1] * y + s.inv_z[2];
                    for x in x0..x1 {
                        let iz = s.inv_z[0] * (x as f64 + 0.5) + row_z;
                        let i = base + x;
                        // nearer wins; a tie keeps the earlier, lower id
                        if iz > depth[i] {
                            depth[i] = iz;
                            out[i] = s.id;
                        }
                    }
                }
            }
        });
    ids
}

/// A camera's views for the CPU rasterizer, planned once per camera.
#[derive(Debug)]
pub struct RasterCamera {
    pub plan: ViewPlan,
}

/// The current scene's triangles (world frame) and their planes.
#[derive(Debug)]
struct SceneTriangles {
    key: (usize, u64, usize),
    triangles: Arc<[[Vec3; 3]]>,
    planes: Arc<[TrianglePlane]>,
}

/// The CPU rasterizer: the G-buffer of the wgpu path from views rasterized
/// in Rust, the same bytes on every machine.
#[derive(Debug, Default)]
pub struct CpuRasterizer {
    scene: Mutex<Option<SceneTriangles>>,
}

impl CpuRasterizer {
    /// The views of a camera's `rays` at `oversample` texels per ray spacing.
    pub fn camera(&self, rays: &CameraRays, oversample: f32) -> RasterCamera {
        RasterCamera {
            plan: ViewPlan::new(rays, oversample),
        }
    }

    /// The static scene's triangles and planes, made once per scene.
    fn scene(&self, scene: &Scene) -> (Arc<[[Vec3; 3]]>, Arc<[TrianglePlane]>) {
        let mut cur = self.scene.lock().expect("scene lock");
        let key = scene_key(scene);
        if cur.as_ref().is_none_or(|s| s.key != key) {
            let triangles: Arc<[[Vec3; 3]]> = scene.mesh.triangles_m().into();
            let planes = static_planes(scene);
            *cur = Some(SceneTriangles {
                key,
                triangles,
                planes,
            });
        }
        let s = cur.as_ref().expect("set");
        (s.triangles.clone(), s.planes.clone())
    }

    /// The G-buffer of `rays` (the rays `cam` was planned from) at the
    /// camera pose in the world at its time, and what the views saw (for
    /// the edge pixels' sub-pixel rays).
    pub fn gbuffer<'a, 'w>(
        &self,
        cam: &'a RasterCamera,
        world: &'a WorldAt<'w>,
        world_from_camera: &Affine3A,
        rays: &CameraRays,
    ) -> (GBuffer, FrameVisibility<'a, 'w>) {
        let (triangles, planes) = self.scene(world.scene);
        let actors: Vec<([Vec3; 3], Surface)> = world.actor_triangles().collect();
        let actor_tris: Vec<[Vec3; 3]> = actors.iter().map(|a| a.0).collect();
        let ids = cam
            .plan
            .views
            .iter()
            .map(|v| {
                let vfw = view_from_world(world_from_camera, v.camera_from_view);
                rasterize_view(v, &vfw, &[&triangles, &actor_tris])
            })
            .collect();
        let vis = Visibility::new(ids, actors, planes);
        let (g, frame, _) = resolve_all(&cam.plan, vis, world, world_from_camera, rays);
        (g, frame)
    }
}

/// The view frame's map from the world: `world_from_camera` then the view's
/// axes (`camera_from_view`'s columns).
pub fn view_from_world(world_from_camera: &Affine3A, camera_from_view: Mat3) -> Affine3A {
    Affine3A::from_mat3(camera_from_view.transpose()) * world_from_camera.inverse()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(width: u32, height: u32) -> View {
        // looking along +z, tangents -1 .. 1
        View {
            camera_from_view: Mat3::IDENTITY,
            u0: -1.0,
            u1: 1.0,
            v0: -1.0,
            v1: 1.0,
            width,
            height,
        }
    }

    #[test]
    fn a_square_covers_its_texels_and_the_nearer_square_wins() {
        let v = view(40, 40);
        // a square 2 m away over tangents -0.5 .. 0.5 (texels 10 .. 30), as two
        // triangles, and a smaller one 1 m away over -0.25 .. 0.25 in front
        let sq = |half: f32, z: f32| {
            let (a, b, c, d) = (
                Vec3::new(-half, -half, z),
                Vec3::new(half, -half, z),
                Vec3::new(half, half, z),
                Vec3::new(-half, half, z),
            );
            [[a, b, c], [a, c, d]]
        };
        let mut tris = sq(1.0, 2.0).to_vec();
        tris.extend(sq(0.25, 1.0));
        let ids = rasterize_view(&v, &Affine3A::IDENTITY, &[&tris]);
        let at = |x: usize, y: usize| ids[y * 40 + x];
        // outside: nothing; the far square's two halves; the near one in the middle
        assert_eq!(at(5, 5), 0);
        assert_eq!(at(9, 20), 0);
        assert!([1, 2].contains(&at(10, 20)) && [1, 2].contains(&at(29, 20)));
        assert_eq!(at(30, 20), 0);
        assert!([3, 4].contains(&at(20, 20)));
        // covered texels: the far square 20 x 20, no cracks on its diagonal
        let covered = ids.iter().filter(|&&i| i != 0).count();
        assert_eq!(covered, 400);
        let near = ids.iter().filter(|&&i| i == 3 || i == 4).count();
        assert_eq!(near, 100);
    }

    /// The nearest triangle a texel centre's ray hits (f64 Moller-Trumbore),
    /// with the distance of the hit to that triangle's nearest edge in
    /// barycentric units (small: a texel on an edge, either answer is right).
    fn nearest_by_ray(v: &View, x: usize, y: usize, tris: &[[Vec3; 3]]) -> Option<(u32, f64)> {
        let (w, h) = (v.width as f64, v.height as f64);
        let u = v.u0 as f64 + (x as f64 + 0.5) / w * (v.u1 - v.u0) as f64;
        let t = v.v1 as f64 - (y as f64 + 0.5) / h * (v.v1 - v.v0) as f64;
        let d = glam::DVec3::new(u, t, 1.0);
        let mut best: Option<(f64, u32, f64)> = None;
        for (k, tri) in tris.iter().enumerate() {
            let [a, b, c] = tri.map(|p| p.as_dvec3());
            let (e1, e2) = (b - a, c - a);
            let p = d.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-12 {
                continue;
            }
            let s = -a;
            let bu = s.dot(p) / det;
            let q = s.cross(e1);
            let bv = d.dot(q) / det;
            let tt = e2.dot(q) / det;
            let margin = bu.min(bv).min(1.0 - bu - bv);
            if margin >= -1e-9 && tt * d.z >= NEAR_M && best.is_none_or(|b| tt < b.0) {
                best = Some((tt, k as u32 + 1, margin));
            }
        }
        best.map(|b| (b.1, b.2))
    }

    #[test]
    fn every_texel_holds_the_nearest_triangle_its_centre_ray_hits() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let v = view(48, 40);
        for round in 0..20 {
            // triangles in front, across the near plane and behind, small and large
            let tris: Vec<[Vec3; 3]> = (0..30)
                .map(|_| {
                    let c = Vec3::new(
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-1.0..8.0),
                    );
                    let size = if rng.random_bool(0.3) { 6.0 } else { 1.5 };
                    std::array::from_fn(|_| {
                        c + Vec3::new(
                            rng.random_range(-size..size),
                            rng.random_range(-size..size),
                            rng.random_range(-size..size),
                        )
                    })
                })
                .collect();
            let ids = rasterize_view(&v, &Affine3A::IDENTITY, &[&tris]);
            let (mut checked, mut covered) = (0, 0);
            for y in 0..40 {
                for x in 0..48 {
                    let got = ids[y * 48 + x];
                    match nearest_by_ray(&v, x, y, &tris) {
                        // a texel centre within 1e-6 of an edge may go either way
                        Some((_, margin)) if margin < 1e-6 => {}
                        Some((id, _)) => {
                            assert_eq!(got, id, "round {round}, texel ({x}, {y})");
                            checked += 1;
                            covered += 1;
                        }
                        None => {
                            assert_eq!(got, 0, "round {round}, texel ({x}, {y})");
                            checked += 1;
                        }
                    }
                }
            }
            assert!(checked > 1900 && covered > 100, "{checked} {covered}");
        }
    }

    #[test]
    fn triangles_behind_or_across_the_near_plane_are_clipped() {
        let v = view(20, 20);
        // a floor under the viewer reaching from behind it to 10 m ahead
        let floor = [
            [
                Vec3::new(-5.0, -1.0, -3.0),
                Vec3::new(5.0, -1.0, -3.0),
                Vec3::new(5.0, -1.0, 10.0),
            ],
            [
                Vec3::new(-5.0, -1.0, -3.0),
                Vec3::new(5.0, -1.0, 10.0),
                Vec3::new(-5.0, -1.0, 10.0),
            ],
        ];
        let behind = [[
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(1.0, -1.0, -2.0),
            Vec3::new(0.0, 1.0, -2.0),
        ]];
        let mut tris = floor.to_vec();
        tris.extend(behind);
        let ids = rasterize_view(&v, &Affine3A::IDENTITY, &[&tris]);
        // the lower half sees the floor (below the horizon v < 0 at z up to
        // 10 m: tangent -0.1), the upper half nothing, the triangle behind never
        assert!(ids.iter().all(|&i| i != 3));
        assert!(ids[..20 * 10].iter().all(|&i| i == 0));
        assert!(ids[20 * 19..].iter().all(|&i| i == 1 || i == 2));
    }
}
