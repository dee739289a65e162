//! Oracle labels: exact voxelization of the scene's surfaces into the grid.
//!
//! A voxel is the half-open cube [corner, corner + voxel) (the floor rule of
//! [`GridSpec::index_of`]), so a surface lying exactly on a cell boundary
//! belongs to the upper cell only. When surfaces of several classes pass
//! through one voxel, the class with the highest [`class_priority`] wins:
//! thin and small objects before large structures before ground, so a pole
//! or a pedestrian is never swallowed by the road it stands on.
//!
//! Solids reach into the ground so that they meet it on slopes (a
//! building's box 0.6 m, a sidewalk's slab 0.15 m, posts 0.1 m), and those
//! faces are no surface anyone sees: a face's part inside a voxel that lies
//! wholly [`BURIED_MARGIN_M`] or more under the ground mesh marks nothing
//! ([`voxelize_static`]), and a voxel wholly that far under it is cleared
//! ([`clear_buried`]). Without the first, a slab's underside kept the voxel
//! below a ground voxel whose top lay within the margin of the ground (2.5 %
//! of the urban street's occupied voxels under a tilted grid); without the
//! second the urban street had a building floor 1.2 m under the LiDAR, 16 %
//! of its occupied voxels.

use super::grid::GridSpec;
use super::tri_box::triangle_overlaps_box;
use crate::class::{Class, FREE};
use crate::mesh::Mesh;
use glam::{Affine3A, Vec3};

/// Shrink of the upper box faces that makes voxels half-open (m). It
/// exceeds the float error of a corner computed as min + i voxel (about
/// 1e-6 at the grid's edge: with a 1e-6 shrink a surface on a boundary
/// marked both cells); a surface within it under a boundary marks neither.
const HALF_OPEN_EPS_M: f32 = 1e-5;

/// A voxel whose eight corners all lie this far (m) or more under the ground
/// mesh is buried. The margin covers where a box spans a valley crease
/// between two tile triangles, whose ground can dip below the box's top
/// between corners that lie under it. Bounded by the slope change across a
/// crease (the relief's curvature, 0.13 / m at most, over a 2 m tile) times
/// half a voxel's diagonal across (0.28 m), 7 cm in the worst case; sampled (forest
/// relief, 200,000 boxes at random places, yaws and tilts up to 0.1 rad),
/// the top of a box whose corners are all under the ground rose at most
/// 2.0 cm above it. The margin is the bound's, so no voxel holding a
/// visible surface is freed; a buried face's part less than 8 cm under the ground
/// keeps its voxel.
pub const BURIED_MARGIN_M: f32 = 0.08;

/// Priority of a class when several share a voxel (higher wins).
pub fn class_priority(c: Class) -> u8 {
    match c {
        Class::Pedestrian => 12,
        Class::Bicycle => 11,
        Class::Motorcycle => 10,
        Class::Car => 9,
        Class::Pillar => 8,
        Class::Barrier => 7,
        Class::Manmade => 6,
        Class::Vegetation => 5,
        Class::Building => 4,
        Class::Sidewalk => 3,
        Class::DriveableSurface => 2,
        Class::Terrain => 1,
    }
}

/// Voxelizes the mesh into a dense C-order label array (0 free, 1..12).
/// `grid_from_world` places the mesh into the grid frame.
pub fn voxelize_mesh(mesh: &Mesh, grid_from_world: &Affine3A, grid: &GridSpec) -> Vec<u8> {
    let mut labels = vec![FREE; grid.len()];
    for (ti, w) in culled_triangles(mesh, grid_from_world, grid) {
        let g = w.map(|p| grid_from_world.transform_point3(p));
        rasterize_triangle(g, mesh.surfaces[ti].class, grid, &mut labels);
    }
    labels
}

/// Voxelizes the world at one time: the static mesh plus every actor where
/// it is. A face's part [`BURIED_MARGIN_M`] or more under the ground marks
/// no voxel ([`rasterize_above_ground`]), and a voxel wholly that far under
/// it is cleared ([`clear_buried`]).
pub fn voxelize_world(
    world: &crate::world::WorldAt,
    grid_from_world: &Affine3A,
    grid: &GridSpec,
) -> Vec<u8> {
    let scene = world.scene;
    let mut labels = voxelize_static(scene, grid_from_world, grid);
    for (tri, surface) in world.actor_triangles() {
        rasterize_triangle(
            tri.map(|p| grid_from_world.transform_point3(p)),
            surface.class,
            grid,
            &mut labels,
        );
    }
    clear_buried(&mut labels, scene, grid_from_world, grid);
    labels
}

/// The static mesh of `scene` voxelized, a face's part [`BURIED_MARGIN_M`]
/// or more under the ground marking no voxel (without ground tiles, every
/// face's voxels: [`voxelize_mesh`]).
pub fn voxelize_static(
    scene: &crate::Scene,
    grid_from_world: &Affine3A,
    grid: &GridSpec,
) -> Vec<u8> {
    let Some(tiles) = scene.ground_tiles.as_ref() else {
        return voxelize_mesh(&scene.mesh, grid_from_world, grid);
    };
    let world_from_grid = grid_from_world.inverse();
    // how far a grid point lies under the ground (m; none off the tiles)
    let depth = |p: Vec3| {
        let w = world_from_grid.transform_point3(p);
        tiles.height_m(&scene.mesh, w.x, w.y).map(|h| h - w.z)
    };
    let mut labels = vec![FREE; grid.len()];
    for (ti, w) in culled_triangles(&scene.mesh, grid_from_world, grid) {
        let g = w.map(|p| grid_from_world.transform_point3(p));
        let class = scene.mesh.surfaces[ti].class;
        rasterize_above_ground(g, class, grid, &mut labels, &depth);
    }
    labels
}

/// The mesh's triangles (index, world corners) that may reach the grid: a
/// test of their bounds against the grid's bounding sphere.
fn culled_triangles<'a>(
    mesh: &'a Mesh,
    grid_from_world: &Affine3A,
    grid: &GridSpec,
) -> impl Iterator<Item = (usize, [Vec3; 3])> + 'a {
    let (gmin, gmax) = (grid.min(), grid.max());
    let world_from_grid = grid_from_world.inverse();
    let center_w = world_from_grid.transform_point3((gmin + gmax) * 0.5);
    let radius = (gmax - gmin).length() * 0.5;
    mesh.triangles
        .iter()
        .enumerate()
        .filter_map(move |(ti, tri)| {
            let w = tri.map(|v| mesh.vertices_m[v as usize]);
            let (lo_w, hi_w) = (w[0].min(w[1]).min(w[2]), w[0].max(w[1]).max(w[2]));
            (center_w.clamp(lo_w, hi_w).distance(center_w) <= radius).then_some((ti, w))
        })
}

/// [`rasterize_triangle`] for a static face, leaving out the voxels where
/// its part inside lies wholly [`BURIED_MARGIN_M`] or more under the ground
/// (`depth`: how far a grid point lies under it): the slab's underside or a
/// wall's buried foot one voxel below a ground voxel. Only a face with a
/// corner that deep is clipped to each voxel (its part's corners tested).
pub fn rasterize_above_ground(
    g: [Vec3; 3],
    class: Class,
    grid: &GridSpec,
    labels: &mut [u8],
    depth: &dyn Fn(Vec3) -> Option<f32>,
) {
    let deep = |p: Vec3| depth(p).is_some_and(|d| d >= BURIED_MARGIN_M);
    if !g.iter().any(|&p| deep(p)) {
        return rasterize_triangle(g, class, grid, labels);
    }
    rasterize_with(g, class, grid, labels, &|lo, hi| {
        !clip_to_box(g, lo, hi).iter().all(|&p| deep(p))
    });
}

/// The polygon of triangle `g` inside the box [lo, hi] (Sutherland-Hodgman
/// against its six faces; empty where they do not meet).
fn clip_to_box(g: [Vec3; 3], lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    let mut poly = g.to_vec();
    for axis in 0..3 {
        for (bound, keep_below) in [(lo[axis], false), (hi[axis], true)] {
            let inside = |p: Vec3| match keep_below {
                true => p[axis] <= bound,
                false => p[axis] >= bound,
            };
            let mut out = Vec::with_capacity(poly.len() + 2);
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                if inside(a) {
                    out.push(a);
                }
                if inside(a) != inside(b) {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    let mut p = a + (b - a) * t;
                    p[axis] = bound;
                    out.push(p);
                }
            }
            poly = out;
            if poly.is_empty() {
                return poly;
            }
        }
    }
    poly
}

/// Frees the labelled voxels of `labels` (grid `grid` at `grid_from_world`)
/// that lie wholly under `scene`'s ground mesh: all eight corners
/// [`BURIED_MARGIN_M`] or more below the ground tile under them. A scene
/// without tiles keeps every voxel. Returns how many were freed.
pub fn clear_buried(
    labels: &mut [u8],
    scene: &crate::Scene,
    grid_from_world: &Affine3A,
    grid: &GridSpec,
) -> usize {
    let Some(tiles) = scene.ground_tiles.as_ref() else {
        return 0;
    };
    let world_from_grid = grid_from_world.inverse();
    let buried = |idx: [usize; 3]| {
        let lo = grid.corner_m(idx);
        (0..8).all(|k| {
            let corner =
                lo + Vec3::new((k & 1) as f32, (k >> 1 & 1) as f32, (k >> 2) as f32) * grid.voxel_m;
            let p = world_from_grid.transform_point3(corner);
            tiles
                .height_m(&scene.mesh, p.x, p.y)
                .is_some_and(|h| p.z <= h - BURIED_MARGIN_M)
        })
    };
    let mut freed = 0;
    for f in 0..labels.len() {
        if labels[f] != FREE && buried(grid.unflat(f)) {
            labels[f] = FREE;
            freed += 1;
        }
    }
    freed
}

/// Marks every voxel the triangle (in the grid frame) passes through.
pub fn rasterize_triangle(g: [Vec3; 3], class: Class, grid: &GridSpec, labels: &mut [u8]) {
    rasterize_with(g, class, grid, labels, &|_, _| true);
}

/// [`rasterize_triangle`], marking only the voxels (box lo, hi) that
/// `counts` accepts of those the triangle passes through.
fn rasterize_with(
    g: [Vec3; 3],
    class: Class,
    grid: &GridSpec,
    labels: &mut [u8],
    counts: &dyn Fn(Vec3, Vec3) -> bool,
) {
    let (gmin, v) = (grid.min(), grid.voxel_m);
    let lo = g[0].min(g[1]).min(g[2]);
    let hi = g[0].max(g[1]).max(g[2]);
    let mut range = [(0usize, 0usize); 3];
    for a in 0..3 {
        let i0 = ((lo[a] - gmin[a]) / v).floor();
        let i1 = ((hi[a] - gmin[a]) / v).floor();
        if i1 < 0.0 || i0 >= grid.dims[a] as f32 {
            return;
        }
        range[a] = (i0.max(0.0) as usize, (i1 as usize).min(grid.dims[a] - 1));
    }
    let prio = class_priority(class);
    for x in range[0].0..=range[0].1 {
        for y in range[1].0..=range[1].1 {
            for z in range[2].0..=range[2].1 {
                let idx = [x, y, z];
                let c_lo = grid.corner_m(idx);
                let c_hi = c_lo + Vec3::splat(v - HALF_OPEN_EPS_M);
                if !triangle_overlaps_box(g[0], g[1], g[2], c_lo, c_hi) || !counts(c_lo, c_hi) {
                    continue;
                }
                let f = grid.flat(idx);
                let old = Class::from_id(labels[f]);
                if old.is_none_or(|o| class_priority(o) < prio) {
                    labels[f] = class.id();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::ids;
    use crate::mesh::Surface;

    fn surf(c: Class) -> Surface {
        Surface {
            class: c,
            material: ids::CONCRETE,
            instance: 1,
        }
    }

    fn occupied(labels: &[u8], g: &GridSpec) -> Vec<[usize; 3]> {
        (0..labels.len())
            .filter(|&f| labels[f] != 0)
            .map(|f| g.unflat(f))
            .collect()
    }

    #[test]
    fn axis_aligned_box_gives_its_shell() {
        let g = GridSpec::default();
        let mut m = Mesh::default();
        // box from (0.1, 0.1, 0.1) to (1.3, 0.9, 0.9): cells x 32..=35, y 32..=34, z 6..=8;
        // of those 36, the two cells (33..=34, 33, 7) lie strictly inside and stay free.
        m.add_box(
            Vec3::new(0.7, 0.5, 0.5),
            Vec3::new(1.2, 0.8, 0.8),
            0.0,
            surf(Class::Building),
        );
        let l = voxelize_mesh(&m, &Affine3A::IDENTITY, &g);
        let occ = occupied(&l, &g);
        assert_eq!(occ.len(), 34);
        assert!(occ.iter().all(|i| (32..=35).contains(&i[0])
            && (32..=34).contains(&i[1])
            && (6..=8).contains(&i[2])));
        assert_eq!(l[g.flat([33, 33, 7])], 0);
        assert_eq!(l[g.flat([34, 33, 7])], 0);
        assert!(occ.iter().all(|&i| l[g.flat(i)] == Class::Building.id()));
    }

    #[test]
    fn horizontal_plane_on_and_off_a_boundary() {
        let g = GridSpec::default();
        for (z, layer) in [(0.0f32, 6usize), (0.1, 6), (-0.0001, 5), (-2.4, 0)] {
            let mut m = Mesh::default();
            let s = surf(Class::Terrain);
            m.add_quad(
                Vec3::new(-30., -30., z),
                Vec3::new(30., -30., z),
                Vec3::new(30., 30., z),
                Vec3::new(-30., 30., z),
                s,
            );
            let l = voxelize_mesh(&m, &Affine3A::IDENTITY, &g);
            let occ = occupied(&l, &g);
            assert_eq!(occ.len(), 64 * 64, "z = {z}");
            assert!(occ.iter().all(|i| i[2] == layer), "z = {z}");
        }
    }

    #[test]
    fn a_faces_part_deep_under_the_ground_marks_no_voxel() {
        // ground at grid z = -0.74 (in layer 4, 6 cm above layer 3's top);
        // a sidewalk slab's underside 0.15 m under it, in layer 3; a wall
        // from -1.34 up through the ground
        let g = GridSpec::default();
        let ground_z = -0.74f32;
        let depth = |p: Vec3| Some(ground_z - p.z);
        let quad = |z: f32| {
            let c = [(-1.9, -1.9), (1.9, -1.9), (1.9, 1.9), (-1.9, 1.9)]
                .map(|(x, y)| Vec3::new(x, y, z));
            [[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
        };
        let layer = |l: &[u8], z: usize| occupied(l, &g).iter().filter(|i| i[2] == z).count();
        let (mut plain, mut above) = (vec![FREE; g.len()], vec![FREE; g.len()]);
        for t in quad(ground_z - 0.15) {
            rasterize_triangle(t, Class::Sidewalk, &g, &mut plain);
            rasterize_above_ground(t, Class::Sidewalk, &g, &mut above, &depth);
        }
        // corner by corner, layer 3's voxels are not buried (their tops are
        // 6 cm under the ground), but the underside in them is
        assert_eq!(layer(&plain, 3), 100);
        assert_eq!(layer(&above, 3), 0);
        // the ground itself, and a face reaching up through it, keep theirs
        let mut ground = vec![FREE; g.len()];
        for t in quad(ground_z) {
            rasterize_above_ground(t, Class::Sidewalk, &g, &mut ground, &depth);
        }
        assert_eq!(layer(&ground, 4), 100);
        let (a, b, c, d) = (
            Vec3::new(1.1, -1.1, -1.34),
            Vec3::new(1.1, 1.1, -1.34),
            Vec3::new(1.1, 1.1, 2.0),
            Vec3::new(1.1, -1.1, 2.0),
        );
        let mut wall = vec![FREE; g.len()];
        for t in [[a, b, c], [a, c, d]] {
            rasterize_above_ground(t, Class::Building, &g, &mut wall, &depth);
        }
        // layer 3 (-1.2 .. -0.8) reaches within 8 cm of the ground: kept, as
        // corner by corner; layer 2 (-1.6 .. -1.2) wholly deeper: not marked
        assert_eq!(
            (layer(&wall, 2), layer(&wall, 3), layer(&wall, 4)),
            (0, 6, 6)
        );
    }

    #[test]
    fn sloped_plane_marks_a_staircase() {
        let g = GridSpec::default();
        let mut m = Mesh::default();
        // z = 0.1 x + 0.2 (slope 5.7 deg): within each x column z spans 0.04 m, so one
        // or two layers per column; every column x is marked at layer floor((z + 2.4) / 0.4)
        let f = |x: f32| 0.1 * x + 0.2;
        m.add_quad(
            Vec3::new(-12.8, -20., f(-12.8)),
            Vec3::new(12.8, -20., f(12.8)),
            Vec3::new(12.8, 20., f(12.8)),
            Vec3::new(-12.8, 20., f(-12.8)),
            surf(Class::Terrain),
        );
        let l = voxelize_mesh(&m, &Affine3A::IDENTITY, &g);
        for xi in 0..64 {
            let x0 = -12.8 + xi as f32 * 0.4;
            let (z_lo, z_hi) = (f(x0), f(x0 + 0.4));
            let k_lo = ((z_lo + 2.4) / 0.4).floor() as usize;
            let k_hi = (((z_hi + 2.4) / 0.4) - 1e-4).floor() as usize;
            for k in 0..16 {
                let want = (k_lo..=k_hi).contains(&k);
                assert_eq!(l[g.flat([xi, 10, k])] != 0, want, "x {xi} z {k}");
            }
        }
    }

    #[test]
    fn thin_pole_fills_one_column_and_wins_over_ground() {
        let g = GridSpec::default();
        let mut m = Mesh::default();
        m.add_quad(
            Vec3::new(-30., -30., 0.05),
            Vec3::new(30., -30., 0.05),
            Vec3::new(30., 30., 0.05),
            Vec3::new(-30., 30., 0.05),
            surf(Class::DriveableSurface),
        );
        m.add_cylinder(
            Vec3::new(1.0, 1.0, -0.5),
            Vec3::new(1.0, 1.0, 3.0),
            0.05,
            8,
            surf(Class::Pillar),
        );
        let l = voxelize_mesh(&m, &Affine3A::IDENTITY, &g);
        // (1.0, 1.0) lies in cell (34, 34); z from -0.5 to 3.0 spans layers 4..=13
        for k in 4..=13 {
            assert_eq!(l[g.flat([34, 34, k])], Class::Pillar.id(), "layer {k}");
        }
        assert_eq!(l[g.flat([34, 34, 14])], 0);
        assert_eq!(l[g.flat([33, 34, 6])], Class::DriveableSurface.id());
    }

    #[test]
    fn shapes_straddling_the_grid_edge_are_clipped() {
        let g = GridSpec::default();
        let mut m = Mesh::default();
        m.add_box(
            Vec3::new(12.8, 0.2, 0.2),
            Vec3::new(2.0, 0.4, 0.4),
            0.0,
            surf(Class::Car),
        );
        let l = voxelize_mesh(&m, &Affine3A::IDENTITY, &g);
        let occ = occupied(&l, &g);
        // inside: x in [11.8, 12.8) -> cells 61..=63, y [0, 0.4] -> 32..=33, z [0, 0.4] -> 6..=7
        let cells = |z0: usize| -> Vec<_> {
            (61..=63)
                .flat_map(|x| (32..=33).flat_map(move |y| (z0..=z0 + 1).map(move |z| [x, y, z])))
                .collect()
        };
        let mut got = occ.clone();
        got.sort();
        assert_eq!(got, cells(6));
        // the grid-frame transform moves the box: shifted 0.4 m down, it starts one layer lower
        let t = Affine3A::from_translation(Vec3::new(0.0, 0.0, -0.4));
        let l2 = voxelize_mesh(&m, &t, &g);
        let mut got = occupied(&l2, &g);
        got.sort();
        assert_eq!(got, cells(5));
    }

    #[test]
    fn faces_under_the_ground_are_cleared_and_the_ground_kept() {
        use crate::{Lighting, Scene, SceneType};
        let g = GridSpec::default();
        let is_ground = |c: u8| {
            [Class::DriveableSurface, Class::Sidewalk, Class::Terrain]
                .iter()
                .any(|k| k.id() == c)
        };
        for (t, min_freed) in [
            (SceneType::UrbanStreet, 100),
            (SceneType::Residential, 500),
            (SceneType::Forest, 10),
        ] {
            let scene = Scene::generate(t, Lighting::Day, 11).unwrap();
            let start = scene.route_m[0];
            let lidar = Vec3::new(
                start.x,
                start.y,
                scene.terrain_height_m(start.x, start.y) + 0.6,
            );
            // upright grid, and one tilted as a trotting robot's
            for grid_from_world in [
                Affine3A::from_translation(-lidar),
                (Affine3A::from_translation(lidar)
                    * Affine3A::from_rotation_x(0.05)
                    * Affine3A::from_rotation_y(-0.04))
                .inverse(),
            ] {
                let raw = voxelize_mesh(&scene.mesh, &grid_from_world, &g);
                let mut cleared = raw.clone();
                let freed = clear_buried(&mut cleared, &scene, &grid_from_world, &g);
                assert!(freed >= min_freed, "{t:?}: {freed} freed");
                // face by face: a subset of the corner rule's voxels, the
                // ones left out holding only faces deep under the ground (a
                // kept one may change class: a buried wall no longer wins
                // over the ground it stood in)
                let mut by_face = voxelize_static(&scene, &grid_from_world, &g);
                clear_buried(&mut by_face, &scene, &grid_from_world, &g);
                let count = |l: &[u8]| l.iter().filter(|&&c| c != FREE).count();
                // (a subset by construction; what the rule removes must be
                // something, and the ground must stay: both checked below)
                let tilted = grid_from_world.matrix3 != glam::Mat3A::IDENTITY;
                if t == SceneType::UrbanStreet && tilted {
                    assert!(
                        count(&by_face) < count(&cleared),
                        "{t:?}: the face rule removed nothing"
                    );
                }
                let relabelled = by_face
                    .iter()
                    .zip(&cleared)
                    .filter(|(a, b)| **a != FREE && a != b)
                    .count();
                eprintln!(
                    "{t:?}: {} voxels by the corners, {} by the faces, {relabelled} relabelled",
                    count(&cleared),
                    count(&by_face)
                );
                // every voxel the ground surface passes through is kept
                let tiles = scene.ground_tiles.as_ref().unwrap();
                let mut on_ground = 0;
                for i in 0..=260 {
                    for j in 0..=260 {
                        let (x, y) = (
                            lidar.x - 13.0 + 0.1 * i as f32,
                            lidar.y - 13.0 + 0.1 * j as f32,
                        );
                        let h = tiles.height_m(&scene.mesh, x, y).unwrap();
                        let q = grid_from_world.transform_point3(Vec3::new(x, y, h));
                        if let Some(idx) = g.index_of(q) {
                            assert_ne!(cleared[g.flat(idx)], FREE, "{t:?} {idx:?}");
                            assert_ne!(by_face[g.flat(idx)], FREE, "{t:?} by face {idx:?}");
                            on_ground += 1;
                        }
                    }
                }
                assert!(on_ground > 50_000, "{t:?}: {on_ground}");
                // in the upright grid, nothing is left under a column's lowest ground voxel
                if grid_from_world.matrix3 == glam::Mat3A::IDENTITY {
                    for x in 0..64 {
                        for y in 0..64 {
                            for labels in [&cleared, &by_face] {
                                let col = |z| labels[g.flat([x, y, z])];
                                let Some(z0) = (0..16).find(|&z| is_ground(col(z))) else {
                                    continue;
                                };
                                assert!((0..z0).all(|z| col(z) == FREE), "{t:?} column ({x}, {y})");
                            }
                        }
                    }
                }
            }
        }
    }
}
