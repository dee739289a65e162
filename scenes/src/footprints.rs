//! Where a layout has put things so far, for placing more: the ground cells
//! under the static objects' triangles and the paths of the moving actors.
//!
//! A layout draws its objects in rows and at random; without a look at what
//! stands there already, a scattered tree's trunk went through a building or
//! a parked car, a motorcycle stood inside a car and a row of columns inside
//! the buildings behind it, and their surfaces gave the occupancy labels
//! vegetation and pillar voxels inside buildings.

use crate::actors::Actor;
use crate::material::ids;
use crate::mesh::Mesh;
use glam::Vec2;
use std::collections::HashSet;

/// Side of a ground cell (m).
const CELL_M: f32 = 0.5;

/// The cells covered by the xy bounds of the static objects' triangles (not
/// the ground and other stuff, not foliage: canopies may reach over
/// anything), kept up to date with a growing mesh.
#[derive(Debug, Default)]
pub struct Footprints {
    cells: HashSet<(i32, i32)>,
    /// The cells under buildings alone, which a canopy may not reach over.
    building_cells: HashSet<(i32, i32)>,
    /// Triangles of the mesh already marked.
    scanned: usize,
}

fn cell_of(v: f32) -> i32 {
    (v / CELL_M).floor() as i32
}

impl Footprints {
    /// Marks the triangles added to `mesh` since the last call.
    fn update(&mut self, mesh: &Mesh) {
        for i in self.scanned..mesh.triangles.len() {
            let s = mesh.surfaces[i];
            if s.instance == 0 || s.material == ids::FOLIAGE {
                continue;
            }
            let [a, b, c] = mesh.triangle_m(i);
            let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
            let building = s.class == crate::class::Class::Building;
            for gx in cell_of(lo.x)..=cell_of(hi.x) {
                for gy in cell_of(lo.y)..=cell_of(hi.y) {
                    self.cells.insert((gx, gy));
                    if building {
                        self.building_cells.insert((gx, gy));
                    }
                }
            }
        }
        self.scanned = mesh.triangles.len();
    }

    /// True when no static object of `mesh` (foliage aside) covers a cell
    /// of the square of half side `r_m` around (x, y).
    pub fn free(&mut self, mesh: &Mesh, x: f32, y: f32, r_m: f32) -> bool {
        self.update(mesh);
        square_clear(&self.cells, x, y, r_m)
    }

    /// True when no building of `mesh` covers a cell of the square of half
    /// side `r_m` around (x, y): where a canopy of that radius may spread (a
    /// tree's canopy went 1.7-1.9 m into walls and roofs, and the labels gave
    /// the building's inside vegetation voxels).
    pub fn clear_of_buildings(&mut self, mesh: &Mesh, x: f32, y: f32, r_m: f32) -> bool {
        self.update(mesh);
        square_clear(&self.building_cells, x, y, r_m)
    }
}

/// True when `cells` holds no cell of the square of half side `r_m` around (x, y).
fn square_clear(cells: &HashSet<(i32, i32)>, x: f32, y: f32, r_m: f32) -> bool {
    (cell_of(x - r_m)..=cell_of(x + r_m))
        .all(|gx| (cell_of(y - r_m)..=cell_of(y + r_m)).all(|gy| !cells.contains(&(gx, gy))))
}

/// True when (x, y) lies further than `r_m` plus each actor's half width
/// ([`Actor::half_width_m`]) from every actor's path.
pub fn clear_of_paths(actors: &[Actor], x: f32, y: f32, r_m: f32) -> bool {
    let p = Vec2::new(x, y);
    actors
        .iter()
        .all(|a| a.trajectory.distance_to_path_m(p) > r_m + a.half_width_m())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::class::Class;
    use crate::mesh::Surface;
    use glam::Vec3;

    fn thing(material: u16) -> Surface {
        Surface {
            class: Class::Manmade,
            material,
            instance: 3,
        }
    }

    #[test]
    fn a_box_blocks_its_cells_and_foliage_and_ground_do_not() {
        let mut m = Mesh::default();
        let mut f = Footprints::default();
        assert!(f.free(&m, 0.0, 0.0, 1.0));
        m.add_box(
            Vec3::new(4.0, 4.0, 1.0),
            Vec3::new(2.0, 2.0, 2.0),
            0.0,
            thing(7),
        );
        // the box covers x, y in 3..5
        assert!(!f.free(&m, 4.0, 4.0, 0.1));
        assert!(!f.free(&m, 5.6, 4.0, 0.7));
        assert!(f.free(&m, 6.2, 4.0, 0.5));
        // foliage and ground (instance 0) block nothing
        m.add_ellipsoid(
            Vec3::new(-4.0, 0.0, 3.0),
            Vec3::splat(2.0),
            thing(ids::FOLIAGE),
        );
        let mut ground = thing(2);
        ground.instance = 0;
        m.add_box(Vec3::new(-4.0, -4.0, 0.0), Vec3::splat(2.0), 0.0, ground);
        assert!(f.free(&m, -4.0, 0.0, 0.5) && f.free(&m, -4.0, -4.0, 0.5));
    }
}
