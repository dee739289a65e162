//! Smooth shading normals of the ground tiles.
//!
//! The ground is a mesh of 2 m tiles whose corners lie on the terrain relief
//! ([`crate::layout::terrain_height_m`]); each tile is two flat triangles.
//! Shaded with the triangles' own normals, the relief of the rural, forest
//! and green-space scenes showed as facets, 2 m triangles each lit (and, in
//! the thermal camera, warmed by the sun) a little differently, with edges
//! no real ground has. The tiles' surface is shaded instead with the
//! relief's own normal at the tiles' corners (the height's analytic
//! gradient), interpolated linearly across each triangle from its three
//! corners and renormalized (Phong's normal interpolation): two triangles
//! sharing an edge interpolate between the same two corner normals along
//! it, so the shading is continuous over the ground. Each triangle's
//! interpolation is kept as an affine map of (x, y), a few products a hit.
//! The geometry (ranges, depth, labels) keeps the flat triangles. Flat
//! scenes have no relief and keep the triangles' normals exactly.

use crate::layout::terrain_normal;
use crate::mesh::Mesh;
use crate::scene_type::SceneType;
use glam::{Mat3, Vec3};
use std::ops::Range;

/// The ground tiles' normal fields and which triangles of the mesh are tiles.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundNormals {
    /// The tiles' triangles in the scene's mesh.
    pub triangles: Range<u32>,
    /// Per tile triangle, the interpolated normal as `[a, b, c]`:
    /// a + b x + c y at the point (x, y) (before normalizing).
    fields: Vec<[Vec3; 3]>,
}

impl GroundNormals {
    /// The normals of the tiles `triangles` of `mesh`, a scene of type `t`
    /// with relief phases `phases`; None where the relief is flat.
    pub fn new(
        t: SceneType,
        phases: [f32; 3],
        triangles: Range<u32>,
        mesh: &Mesh,
    ) -> Option<GroundNormals> {
        if crate::layout::relief_m(t) == 0.0 || triangles.is_empty() {
            return None;
        }
        let fields = triangles
            .clone()
            .map(|k| {
                let v = mesh.triangle_m(k as usize);
                let n = v.map(|p| terrain_normal(t, phases, p.x, p.y));
                // rows (1, x_i, y_i): n_i = a + b x_i + c y_i, per component
                let m = Mat3::from_cols(
                    Vec3::ONE,
                    Vec3::new(v[0].x, v[1].x, v[2].x),
                    Vec3::new(v[0].y, v[1].y, v[2].y),
                )
                .inverse();
                let comps = |f: fn(Vec3) -> f32| m * Vec3::new(f(n[0]), f(n[1]), f(n[2]));
                let (nx, ny, nz) = (comps(|q| q.x), comps(|q| q.y), comps(|q| q.z));
                [
                    Vec3::new(nx.x, ny.x, nz.x),
                    Vec3::new(nx.y, ny.y, nz.y),
                    Vec3::new(nx.z, ny.z, nz.z),
                ]
            })
            .collect();
        Some(GroundNormals { triangles, fields })
    }

    /// The shading normal (unit, upwards) at point `p_m` of mesh triangle
    /// `triangle`, or None when the triangle is no ground tile.
    #[inline]
    pub fn normal(&self, triangle: usize, p_m: Vec3) -> Option<Vec3> {
        let [a, b, c] = self
            .fields
            .get((triangle as u32).checked_sub(self.triangles.start)? as usize)?;
        let n = *a + *b * p_m.x + *c * p_m.y;
        // |n|^2 lies within 0.01 of 1 on most tiles (the corners' normals
        // differ by a few degrees; up to 0.021 off on the steepest forest
        // tiles, which take the exact branch): there the series of 1 / |n|
        // to second order is exact to 3e-7, without a square root and a
        // division
        let e = 1.0 - n.length_squared();
        Some(match e.abs() < 0.01 {
            // 1 / sqrt(1 - e) = 1 + e / 2 + 3 e^2 / 8 + O(e^3)
            true => n * (1.0 + e * (0.5 + 0.375 * e)),
            false => n.normalize(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Lighting, Scene};

    #[test]
    fn tile_normals_are_smooth_and_follow_the_relief() {
        let s = Scene::generate(SceneType::Rural, Lighting::Day, 3).unwrap();
        let g = s.ground_normals.as_ref().expect("the rural relief");
        let range = g.triangles.clone();
        let mesh = &s.mesh;
        assert!(range.len() > 1000, "{range:?}");
        assert_eq!(g.fields.len(), range.len());
        // every tile triangle is a ground class; its shading normal stays
        // within a few degrees of its facet's and at the corners is the
        // relief's own
        let (mut max_dev, mut n_tested) = (0.0f32, 0);
        for t in range.clone().step_by(7) {
            let [a, b, c] = mesh.triangle_m(t as usize);
            let facet = (b - a).cross(c - a).normalize();
            let centre = (a + b + c) / 3.0;
            let n = g.normal(t as usize, centre).unwrap();
            assert!((n.length() - 1.0).abs() < 1e-5, "{}", n.length());
            max_dev = max_dev.max(n.dot(facet).clamp(-1.0, 1.0).acos().to_degrees());
            let want = terrain_normal(s.scene_type, s.terrain_phases, a.x, a.y);
            assert!(
                g.normal(t as usize, a).unwrap().dot(want) > 0.999_999,
                "{t}"
            );
            n_tested += 1;
        }
        assert!(n_tested > 100);
        assert!(max_dev < 6.0 && max_dev > 0.2, "{max_dev} deg");
        // continuous across a tile edge: the normals on either side of
        // x = 0 agree, where the facets' differ
        let p = Vec3::new(0.0, 3.3, 0.0);
        let (left, right) = (p - Vec3::X * 1e-3, p + Vec3::X * 1e-3);
        let tri_at = |q: Vec3| {
            s.cast_ray(q + Vec3::Z * 5.0, -Vec3::Z, 20.0)
                .map(|h| (h.normal, h.point_m))
                .unwrap()
        };
        let ((nl, _), (nr, _)) = (tri_at(left), tri_at(right));
        assert!(nl.dot(nr) > 0.999_99, "{nl} {nr}");
        // another triangle (a building, a tree) keeps its own normal
        assert_eq!(g.normal(range.end as usize, p), None);
    }

    #[test]
    fn flat_scenes_keep_the_facet_normals() {
        for t in [
            SceneType::Campus,
            SceneType::UrbanStreet,
            SceneType::Residential,
        ] {
            let s = Scene::generate(t, Lighting::Day, 3).unwrap();
            assert!(s.ground_normals.is_none(), "{t:?}");
        }
        for t in [SceneType::Rural, SceneType::Forest, SceneType::GreenSpace] {
            let s = Scene::generate(t, Lighting::Day, 3).unwrap();
            assert!(s.ground_normals.is_some(), "{t:?}");
        }
    }
}
