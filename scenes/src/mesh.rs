//! A triangle soup with per-triangle semantics, and builders for the primitive
//! shapes the procedural scenes are made of.

use crate::class::Class;
use crate::material::MaterialId;
use glam::{Quat, Vec3};

/// What a triangle is: the labels every sensor and the occupancy need.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Surface {
    /// Semantic class.
    pub class: Class,
    /// Material id (see [`crate::material`]).
    pub material: MaterialId,
    /// Object instance id; 0 for "stuff" (ground, terrain).
    pub instance: u16,
}

/// Triangles in world coordinates (metres, z up), counter-clockwise seen from outside.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub vertices_m: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub surfaces: Vec<Surface>,
}

impl Mesh {
    /// Appends one triangle.
    pub fn add_triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, s: Surface) {
        let base = self.vertices_m.len() as u32;
        self.vertices_m.extend([a, b, c]);
        self.triangles.push([base, base + 1, base + 2]);
        self.surfaces.push(s);
    }

    /// Appends a planar quad a-b-c-d (counter-clockwise).
    pub fn add_quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3, s: Surface) {
        let base = self.vertices_m.len() as u32;
        self.vertices_m.extend([a, b, c, d]);
        self.triangles.push([base, base + 1, base + 2]);
        self.triangles.push([base, base + 2, base + 3]);
        self.surfaces.extend([s, s]);
    }

    /// Appends a box of the given full size, centred at `center_m`, rotated by `yaw_rad` about z.
    pub fn add_box(&mut self, center_m: Vec3, size_m: Vec3, yaw_rad: f32, s: Surface) {
        self.add_oriented_box(center_m, size_m, Quat::from_rotation_z(yaw_rad), s);
    }

    /// Appends a box with an arbitrary orientation.
    pub fn add_oriented_box(&mut self, center_m: Vec3, size_m: Vec3, rot: Quat, s: Surface) {
        let h = size_m * 0.5;
        let p = |x: f32, y: f32, z: f32| center_m + rot * Vec3::new(x * h.x, y * h.y, z * h.z);
        let c = [
            p(-1., -1., -1.),
            p(1., -1., -1.),
            p(1., 1., -1.),
            p(-1., 1., -1.),
            p(-1., -1., 1.),
            p(1., -1., 1.),
            p(1., 1., 1.),
            p(-1., 1., 1.),
        ];
        let faces = [
            [0, 3, 2, 1], // bottom
            [4, 5, 6, 7], // top
            [0, 1, 5, 4], // -y
            [2, 3, 7, 6], // +y
            [1, 2, 6, 5], // +x
            [3, 0, 4, 7], // -x
        ];
        for f in faces {
            self.add_quad(c[f[0]], c[f[1]], c[f[2]], c[f[3]], s);
        }
    }

    /// Appends a closed cylinder between `a_m` and `b_m` with `segments` sides.
    pub fn add_cylinder(&mut self, a_m: Vec3, b_m: Vec3, radius_m: f32, segments: u32, s: Surface) {
        let axis = (b_m - a_m).normalize();
        let (u, v) = axis.any_orthonormal_pair();
        let ring = |i: u32| {
            let ang = i as f32 / segments as f32 * std::f32::consts::TAU;
            (u * ang.cos() + v * ang.sin()) * radius_m
        };
        for i in 0..segments {
            let (r0, r1) = (ring(i), ring(i + 1));
            self.add_quad(a_m + r0, a_m + r1, b_m + r1, b_m + r0, s);
            self.add_triangle(a_m, a_m + r1, a_m + r0, s);
            self.add_triangle(b_m, b_m + r0, b_m + r1, s);
        }
    }

    /// Appends an axis-aligned ellipsoid (latitude-longitude tessellation).
    pub fn add_ellipsoid(&mut self, center_m: Vec3, radii_m: Vec3, s: Surface) {
        let (n_lon, n_lat) = (10u32, 6u32);
        let p = |i: u32, j: u32| {
            let lon = i as f32 / n_lon as f32 * std::f32::consts::TAU;
            let lat = -std::f32::consts::FRAC_PI_2 + j as f32 / n_lat as f32 * std::f32::consts::PI;
            center_m + radii_m * Vec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin())
        };
        for j in 0..n_lat {
            for i in 0..n_lon {
                let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                if j == 0 {
                    self.add_triangle(a, c, d, s);
                } else if j == n_lat - 1 {
                    self.add_triangle(a, b, c, s);
                } else {
                    self.add_quad(a, b, c, d, s);
                }
            }
        }
    }

    /// Appends a gable roof (a triangular prism) over a footprint centred at `center_m`
    /// (the eave height), ridge along the local x axis.
    pub fn add_gable_roof(&mut self, center_m: Vec3, size_m: Vec3, yaw_rad: f32, s: Surface) {
        let rot = Quat::from_rotation_z(yaw_rad);
        let h = size_m * 0.5;
        let p = |x: f32, y: f32, z: f32| center_m + rot * Vec3::new(x, y, z);
        let (a, b, c, d) = (
            p(-h.x, -h.y, 0.),
            p(h.x, -h.y, 0.),
            p(h.x, h.y, 0.),
            p(-h.x, h.y, 0.),
        );
        let (r0, r1) = (p(-h.x, 0., size_m.z), p(h.x, 0., size_m.z));
        self.add_quad(a, b, r1, r0, s);
        self.add_quad(c, d, r0, r1, s);
        self.add_triangle(b, c, r1, s);
        self.add_triangle(d, a, r0, s);
        self.add_quad(a, d, c, b, s);
    }

    /// Appends all triangles of another mesh.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.vertices_m.len() as u32;
        self.vertices_m.extend_from_slice(&other.vertices_m);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        self.surfaces.extend_from_slice(&other.surfaces);
    }

    /// Appends all triangles of `other`, given in its own frame, moved into
    /// this mesh's frame by `to_self`.
    pub fn append_transformed(&mut self, other: &Mesh, to_self: glam::Affine3A) {
        let first = self.vertices_m.len();
        self.append(other);
        for v in &mut self.vertices_m[first..] {
            *v = to_self.transform_point3(*v);
        }
    }

    /// The three corners of triangle `i`.
    pub fn triangle_m(&self, i: usize) -> [Vec3; 3] {
        let t = self.triangles[i];
        [
            self.vertices_m[t[0] as usize],
            self.vertices_m[t[1] as usize],
            self.vertices_m[t[2] as usize],
        ]
    }

    /// The corners of every triangle, in triangle order.
    pub fn triangles_m(&self) -> Vec<[Vec3; 3]> {
        (0..self.triangles.len())
            .map(|i| self.triangle_m(i))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::ids;

    #[test]
    fn box_is_closed_and_outward() {
        let mut m = Mesh::default();
        let s = Surface {
            class: Class::Building,
            material: ids::BRICK,
            instance: 1,
        };
        m.add_box(Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 4.0, 6.0), 0.0, s);
        assert_eq!(m.triangles.len(), 12);
        // every face normal points away from the centre
        for i in 0..12 {
            let [a, b, c] = m.triangle_m(i);
            let n = (b - a).cross(c - a);
            let mid = (a + b + c) / 3.0 - Vec3::new(1.0, 2.0, 3.0);
            assert!(n.dot(mid) > 0.0, "face {i} points inward");
        }
    }
}
