//! The height of the ground mesh itself: the tiles' triangles under a point.
//!
//! Every scene's ground is a square of [`TILE_M`] tiles from
//! -[`HALF_EXTENT_M`] to +[`HALF_EXTENT_M`] on both axes, row by row in y
//! and x ([`crate::layout`]'s `ground_tiles`), each tile the quad
//! (x0, y0), (x1, y0), (x1, y1), (x0, y1) split along its diagonal from
//! (x0, y0) to (x1, y1) ([`Mesh::add_quad`]). Where the relief bends, the
//! flat 2 m triangles lie up to a few centimetres off the analytic relief
//! ([`crate::layout::terrain_height_m`]); this is the surface the labels
//! and the sensors see, found in constant time from the tile's vertices.

use crate::layout::{terrain_height_m, HALF_EXTENT_M, TILE_M};
use crate::mesh::Mesh;
use crate::scene_type::SceneType;
use std::ops::Range;

/// Tiles a side.
const PER_SIDE: usize = (2.0 * HALF_EXTENT_M / TILE_M) as usize;

/// The tile (column i, row j) under (x, y), clamped to the square, and the
/// point's place in it in tile units (fu, fv: 0..1 inside).
fn tile_under(x: f32, y: f32) -> (usize, usize, f32, f32) {
    let (u, v) = ((x + HALF_EXTENT_M) / TILE_M, (y + HALF_EXTENT_M) / TILE_M);
    let last = (PER_SIDE - 1) as f32;
    let (i, j) = (u.floor().clamp(0.0, last), v.floor().clamp(0.0, last));
    (i as usize, j as usize, u - i, v - j)
}

/// Height (m) at (x, y) of the ground mesh a scene of type `t` and relief
/// `phases` gets, from the relief at the tile's corners alone (no mesh: for
/// the layout, which sets objects on the ground while it builds the mesh;
/// outside the square its border tiles extended). The corners are computed
/// as `layout`'s `ground_tiles` computes its vertices, to the bit.
pub fn height_from_relief_m(t: SceneType, phases: [f32; 3], x: f32, y: f32) -> f32 {
    let (i, j, fu, fv) = tile_under(x, y);
    let x0 = -HALF_EXTENT_M + i as f32 * TILE_M;
    let y0 = -HALF_EXTENT_M + j as f32 * TILE_M;
    let (x1, y1) = (x0 + TILE_M, y0 + TILE_M);
    let h = |x: f32, y: f32| terrain_height_m(t, phases, x, y);
    let (za, zb, zc, zd) = (h(x0, y0), h(x1, y0), h(x1, y1), h(x0, y1));
    // (a, b, c) below the diagonal (fu >= fv), (a, c, d) above it
    if fu >= fv {
        za + fu * (zb - za) + fv * (zc - zb)
    } else {
        za + fv * (zd - za) + fu * (zc - zd)
    }
}

/// The ground tiles' triangles of a scene's mesh.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GroundTiles {
    /// The tiles' triangles in the mesh, two per tile.
    pub triangles: Range<u32>,
}

impl GroundTiles {
    /// The tiles `triangles` of a mesh; None unless the range holds exactly
    /// the square of tiles (a mesh built otherwise has no tiles to look up).
    pub fn new(triangles: Range<u32>) -> Option<GroundTiles> {
        (triangles.len() == 2 * PER_SIDE * PER_SIDE).then_some(GroundTiles { triangles })
    }

    /// Height (m) of the ground mesh `mesh` at (x, y): the plane of the tile
    /// triangle under the point; None outside the tiled square.
    pub fn height_m(&self, mesh: &Mesh, x: f32, y: f32) -> Option<f32> {
        if x.abs() > HALF_EXTENT_M || y.abs() > HALF_EXTENT_M {
            return None;
        }
        let (i, j, fu, fv) = tile_under(x, y);
        let tile = self.triangles.start as usize + 2 * (j * PER_SIDE + i);
        // (a, b, c) below the diagonal (fu >= fv), (a, c, d) above it
        let below = fu >= fv;
        let [p, q, r] = mesh.triangle_m(if below { tile } else { tile + 1 });
        // the plane through the triangle's corners, by its normal
        let normal = (q - p).cross(r - p);
        if normal.z.abs() < 1e-9 {
            return None;
        }
        Some(p.z - (normal.x * (x - p.x) + normal.y * (y - p.y)) / normal.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Lighting, Scene, SceneType};

    /// The height of the tile triangle whose x-y projection holds (x, y),
    /// found by testing every tile triangle.
    fn brute_force_height_m(scene: &Scene, tiles: &GroundTiles, x: f32, y: f32) -> Option<f32> {
        tiles.triangles.clone().find_map(|k| {
            let [a, b, c] = scene.mesh.triangle_m(k as usize);
            let det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            let s = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
            let t = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            (s >= -1e-6 && t >= -1e-6 && s + t <= 1.0 + 1e-6)
                .then_some(a.z + s * (b.z - a.z) + t * (c.z - a.z))
        })
    }

    #[test]
    fn the_height_is_the_tile_triangle_under_the_point() {
        for t in [SceneType::Forest, SceneType::Rural, SceneType::UrbanStreet] {
            let scene = Scene::generate(t, Lighting::Day, 7).unwrap();
            let tiles = scene.ground_tiles.as_ref().expect("tiled ground");
            let mut off_relief = 0.0f32;
            for k in 0..300 {
                // a deterministic scatter over the whole square
                let x = -HALF_EXTENT_M + 2.0 * HALF_EXTENT_M * ((k as f32 * 0.618_034).fract());
                let y = -HALF_EXTENT_M + 2.0 * HALF_EXTENT_M * ((k as f32 * 0.414_214).fract());
                let h = tiles.height_m(&scene.mesh, x, y).unwrap();
                let want = brute_force_height_m(&scene, tiles, x, y).unwrap();
                assert!((h - want).abs() < 1e-4, "{t:?} ({x}, {y}): {h} vs {want}");
                off_relief = off_relief.max((h - scene.terrain_height_m(x, y)).abs());
            }
            // the tiles' corners lie on the relief, their planes within a chord of it
            assert!(off_relief < 0.1, "{t:?}: {off_relief} m off the relief");
            if t != SceneType::UrbanStreet {
                assert!(off_relief > 1e-3, "{t:?}: a relief scene's chords bend");
            }
        }
    }

    #[test]
    fn outside_the_square_and_a_foreign_mesh_have_no_height() {
        let scene = Scene::generate(SceneType::Rural, Lighting::Day, 3).unwrap();
        let tiles = scene.ground_tiles.as_ref().unwrap();
        assert_eq!(tiles.height_m(&scene.mesh, HALF_EXTENT_M + 0.1, 0.0), None);
        assert_eq!(tiles.height_m(&scene.mesh, 0.0, -HALF_EXTENT_M - 0.1), None);
        assert!(tiles
            .height_m(&scene.mesh, HALF_EXTENT_M, HALF_EXTENT_M)
            .is_some());
        assert_eq!(GroundTiles::new(0..10), None);
    }
}
