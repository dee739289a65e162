//! Protocol-emulated labels: the SurroundOcc procedure on the simulated LiDAR.
//!
//! Static points of the whole sequence are aggregated in the world frame
//! (deduplicated on a fine lattice), then for each frame moved into the grid
//! frame, the ego range removed, voxelized (a voxel is occupied when a point
//! falls in it) and labelled with the class of the point nearest to the voxel
//! centre. Moving actors' points are aggregated in each actor's own frame and
//! placed where the actor is at the frame time. Unobserved space counts as
//! free, as in SurroundOcc. Poisson meshing (optional there) is not done.

use super::grid::GridSpec;
use crate::class::FREE;
use glam::{Affine3A, Vec3};
use std::collections::{BTreeMap, HashSet};
use std::ops::Range;

/// Lattice used to deduplicate aggregated points (m).
pub const DEDUP_M: f32 = 0.05;
/// Side of the world tiles used to fetch the points near a frame (m).
const TILE_M: f32 = 8.0;

/// The ego range removed from the labels, in the grid frame (m): the robot's
/// body and legs below the LiDAR (Go2 base 0.376 x 0.094 m, legs +-0.15 m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EgoBox {
    pub min_m: Vec3,
    pub max_m: Vec3,
}

impl Default for EgoBox {
    /// The box of a LiDAR mounted unturned (robot forward = LiDAR +x).
    fn default() -> Self {
        EgoBox {
            min_m: Vec3::new(-0.45, -0.3, -0.75),
            max_m: Vec3::new(0.45, 0.3, 0.1),
        }
    }
}

impl EgoBox {
    /// The box of a LiDAR mounted turned by `mount_yaw_deg` on the body
    /// (base_from_lidar = Rz(yaw), the LiDAR and gravity grids keep the
    /// LiDAR's heading): the body's footprint turned the other way, as the
    /// axis-aligned box around it (at 90 deg the robot lies along y).
    pub fn for_mount_yaw(mount_yaw_deg: f64) -> EgoBox {
        let d = EgoBox::default();
        let half = (d.max_m - d.min_m) * 0.5;
        let (s, c) = (
            mount_yaw_deg.to_radians().sin().abs() as f32,
            mount_yaw_deg.to_radians().cos().abs() as f32,
        );
        let (hx, hy) = (c * half.x + s * half.y, s * half.x + c * half.y);
        EgoBox {
            min_m: Vec3::new(-hx, -hy, d.min_m.z),
            max_m: Vec3::new(hx, hy, d.max_m.z),
        }
    }
}

/// Labelled points of a sequence being gathered frame by frame, deduplicated
/// on the [`DEDUP_M`] lattice as they come; [`CloudBuilder::finish`] gives
/// the compact [`AggregatedCloud`] the frames read.
#[derive(Debug, Default)]
pub struct CloudBuilder {
    points_m: Vec<Vec3>,
    labels: Vec<u8>,
    seen: HashSet<[i32; 3]>,
    /// Per world tile, its points' indices in the order they came.
    tiles: BTreeMap<(i32, i32), Vec<u32>>,
    /// Per moving actor (index into `Scene::actors`): labelled points in its own frame.
    actor_points: BTreeMap<usize, ActorBuilder>,
}

/// The points of one moving actor being gathered in the actor's frame:
/// its cloud and the lattice cells it holds.
#[derive(Debug, Default)]
struct ActorBuilder {
    cloud: ActorCloud,
    seen: HashSet<[i32; 3]>,
}

/// The cell of the deduplication lattice holding `p`.
fn dedup_cell(p: Vec3) -> [i32; 3] {
    [
        (p.x / DEDUP_M).floor() as i32,
        (p.y / DEDUP_M).floor() as i32,
        (p.z / DEDUP_M).floor() as i32,
    ]
}

impl CloudBuilder {
    /// Adds one frame's labelled world points; call in frame order for determinism.
    pub fn add(&mut self, points_m: &[Vec3], labels: &[u8]) {
        for (p, &l) in points_m.iter().zip(labels) {
            if !self.seen.insert(dedup_cell(*p)) {
                continue;
            }
            let idx = self.points_m.len() as u32;
            self.points_m.push(*p);
            self.labels.push(l);
            let tile = ((p.x / TILE_M).floor() as i32, (p.y / TILE_M).floor() as i32);
            self.tiles.entry(tile).or_default().push(idx);
        }
    }

    /// Adds points of moving actor `actor`, given in the actor's own frame
    /// (SurroundOcc aggregates moving objects in their box frames).
    pub fn add_actor(&mut self, actor: usize, points_local_m: &[Vec3], labels: &[u8]) {
        let b = self.actor_points.entry(actor).or_default();
        for (p, &l) in points_local_m.iter().zip(labels) {
            if b.seen.insert(dedup_cell(*p)) {
                b.cloud.points_m.push(*p);
                b.cloud.labels.push(l);
            }
        }
    }

    /// Number of aggregated points.
    pub fn len(&self) -> usize {
        self.points_m.len()
    }

    /// True when no point was added.
    pub fn is_empty(&self) -> bool {
        self.points_m.is_empty()
    }

    /// The cloud the frames read: the static points stored tile by tile
    /// (in the order they came within a tile, the order the frames visit
    /// them), every buffer at its length. The deduplication sets, the
    /// largest part of a long sequence's builder (1.95 M points after the
    /// default's 400 frames: a set of about 4 M slots of 13 bytes), and the
    /// vectors' growth slack go.
    pub fn finish(self) -> AggregatedCloud {
        let mut points_m = Vec::with_capacity(self.points_m.len());
        let mut labels = Vec::with_capacity(self.labels.len());
        let mut tiles = BTreeMap::new();
        for (tile, idxs) in self.tiles {
            let start = points_m.len() as u32;
            points_m.extend(idxs.iter().map(|&i| self.points_m[i as usize]));
            labels.extend(idxs.iter().map(|&i| self.labels[i as usize]));
            tiles.insert(tile, start..points_m.len() as u32);
        }
        let actor_points = self
            .actor_points
            .into_iter()
            .map(|(actor, b)| {
                let mut c = b.cloud;
                c.points_m.shrink_to_fit();
                c.labels.shrink_to_fit();
                (actor, c)
            })
            .collect();
        AggregatedCloud {
            points_m,
            labels,
            tiles,
            actor_points,
        }
    }
}

/// Labelled points of a whole sequence in the world frame, as
/// [`CloudBuilder::finish`] leaves them.
#[derive(Debug, Default)]
pub struct AggregatedCloud {
    /// Static points, tile by tile.
    points_m: Vec<Vec3>,
    labels: Vec<u8>,
    /// Per world tile of [`TILE_M`], the range of its points.
    tiles: BTreeMap<(i32, i32), Range<u32>>,
    /// Per moving actor (index into `Scene::actors`): labelled points in its own frame.
    actor_points: BTreeMap<usize, ActorCloud>,
}

/// The points of one moving actor, aggregated in the actor's frame.
#[derive(Debug, Default)]
struct ActorCloud {
    points_m: Vec<Vec3>,
    labels: Vec<u8>,
}

impl AggregatedCloud {
    /// Number of aggregated static points.
    pub fn len(&self) -> usize {
        self.points_m.len()
    }

    /// True when no static point was added.
    pub fn is_empty(&self) -> bool {
        self.points_m.is_empty()
    }

    /// Bytes the cloud's buffers hold (the tile table aside).
    pub fn buffer_bytes(&self) -> usize {
        let of = |p: &Vec<Vec3>, l: &Vec<u8>| p.capacity() * size_of::<Vec3>() + l.capacity();
        of(&self.points_m, &self.labels)
            + self
                .actor_points
                .values()
                .map(|c| of(&c.points_m, &c.labels))
                .sum::<usize>()
    }

    /// Dense C-order labels of one frame (0 free, 1..12).
    pub fn labels_for_frame(
        &self,
        grid_from_world: &Affine3A,
        grid: &GridSpec,
        ego: &EgoBox,
        world_from_actors: &[(usize, Affine3A)],
    ) -> Vec<u8> {
        let mut labels = vec![FREE; grid.len()];
        let mut best_d2 = vec![f32::INFINITY; grid.len()];
        let mut put = |p: Vec3, label: u8| {
            if p.cmpge(ego.min_m).all() && p.cmple(ego.max_m).all() {
                return;
            }
            let Some(v) = grid.index_of(p) else { return };
            let f = grid.flat(v);
            let d2 = p.distance_squared(grid.center_m(v));
            if d2 < best_d2[f] {
                best_d2[f] = d2;
                labels[f] = label;
            }
        };
        // moving actors re-placed at the frame time
        for (actor, world_from_actor) in world_from_actors {
            if let Some(c) = self.actor_points.get(actor) {
                let grid_from_actor = *grid_from_world * *world_from_actor;
                for (p, &l) in c.points_m.iter().zip(&c.labels) {
                    put(grid_from_actor.transform_point3(*p), l);
                }
            }
        }
        let world_from_grid = grid_from_world.inverse();
        let c = world_from_grid.transform_point3((grid.min() + grid.max()) * 0.5);
        let r = (grid.max() - grid.min()).length() * 0.5 + TILE_M;
        let (tx0, tx1) = (
            ((c.x - r) / TILE_M).floor() as i32,
            ((c.x + r) / TILE_M).floor() as i32,
        );
        let (ty0, ty1) = (
            ((c.y - r) / TILE_M).floor() as i32,
            ((c.y + r) / TILE_M).floor() as i32,
        );
        for tx in tx0..=tx1 {
            for (_, range) in self.tiles.range((tx, ty0)..=(tx, ty1)) {
                let range = range.start as usize..range.end as usize;
                for (p, &l) in self.points_m[range.clone()].iter().zip(&self.labels[range]) {
                    put(grid_from_world.transform_point3(*p), l);
                }
            }
        }
        labels
    }
}

/// The occupied voxels of a dense label array as SurroundOcc rows [x, y, z, label].
pub fn sparse_rows(labels: &[u8], grid: &GridSpec) -> Vec<[i64; 4]> {
    labels
        .iter()
        .enumerate()
        .filter(|(_, &l)| l != FREE && l != crate::class::IGNORE)
        .map(|(f, &l)| {
            let i = grid.unflat(f);
            [i[0] as i64, i[1] as i64, i[2] as i64, l as i64]
        })
        .collect()
}

/// Intersection over union of the occupied voxels of two label arrays, and
/// the fraction of commonly occupied voxels whose labels agree.
pub fn agreement(a: &[u8], b: &[u8]) -> (f64, f64) {
    let (mut inter, mut union, mut same) = (0usize, 0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        let (ox, oy) = (x != FREE && x != 255, y != FREE && y != 255);
        if ox || oy {
            union += 1;
        }
        if ox && oy {
            inter += 1;
            if x == y {
                same += 1;
            }
        }
    }
    let iou = if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    };
    let sem = if inter == 0 {
        1.0
    } else {
        same as f64 / inter as f64
    };
    (iou, sem)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ego_box_turns_with_the_lidars_mount() {
        let d = EgoBox::default();
        assert_eq!(EgoBox::for_mount_yaw(0.0), d);
        // at 90 deg the robot's 0.9 m lies along y, its 0.6 m along x
        let q = EgoBox::for_mount_yaw(90.0);
        assert!(
            (q.max_m.x - 0.3).abs() < 1e-6 && (q.max_m.y - 0.45).abs() < 1e-6,
            "{q:?}"
        );
        assert_eq!((q.min_m.z, q.max_m.z), (d.min_m.z, d.max_m.z));
        assert_eq!(EgoBox::for_mount_yaw(-90.0), q);
        // at 45 deg the box around the turned footprint: (0.45 + 0.3) / sqrt 2
        let h = EgoBox::for_mount_yaw(45.0);
        let want = 0.75 / 2f32.sqrt();
        assert!(
            (h.max_m.x - want).abs() < 1e-6 && (h.max_m.y - want).abs() < 1e-6,
            "{h:?}"
        );
    }

    #[test]
    fn nearest_point_labels_the_voxel_and_ego_is_removed() {
        let g = GridSpec::default();
        let mut builder = CloudBuilder::default();
        // voxel (32, 32, 6) (centre 0.2, 0.2, 0.2) holds label 7 (the other
        // point there lies in the ego box); one point inside the ego box; one
        // duplicate on the lattice; three points in voxel (35, 35, 9) (centre
        // 1.4, 1.4, 1.4), the nearest to its centre neither the first nor the last
        let pts = [
            Vec3::new(1.21, 0.21, 0.19) - Vec3::X,
            Vec3::new(0.02, 0.02, 0.02) + Vec3::X * 0.01,
            Vec3::new(0.0, 0.0, -0.3),
            Vec3::new(0.211, 0.211, 0.191),
            Vec3::new(1.22, 1.22, 1.22),
            Vec3::new(1.35, 1.42, 1.38),
            Vec3::new(1.58, 1.55, 1.57),
        ];
        builder.add(&pts, &[7, 5, 1, 9, 5, 3, 6]);
        assert_eq!(builder.len(), 6);
        // an actor's points, aggregated in its own frame
        builder.add_actor(0, &[Vec3::new(0.1, 0.1, 0.5)], &[4]);
        let cloud = builder.finish();
        assert_eq!(cloud.len(), 6);
        let l = cloud.labels_for_frame(&Affine3A::IDENTITY, &g, &EgoBox::default(), &[]);
        assert_eq!(l[g.flat([32, 32, 6])], 7);
        assert_eq!(l[g.flat([32, 32, 5])], 0);
        let rows = sparse_rows(&l, &g);
        assert_eq!(rows, vec![[32, 32, 6, 7], [35, 35, 9, 3]]);
        // moving the grid 0.4 m forward moves the label one cell back in x
        let l2 = cloud.labels_for_frame(
            &Affine3A::from_translation(Vec3::new(-0.4, 0.0, 0.0)),
            &g,
            &EgoBox::default(),
            &[],
        );
        // an actor's points follow the actor: aggregated at one place, labelled where it is now
        let moved = Affine3A::from_translation(Vec3::new(2.0, 0.0, 0.0));
        let l3 = cloud.labels_for_frame(&Affine3A::IDENTITY, &g, &EgoBox::default(), &[(0, moved)]);
        assert_eq!(l3[g.flat(g.index_of(Vec3::new(2.1, 0.1, 0.5)).unwrap())], 4);
        assert_eq!(sparse_rows(&l2, &g)[0][0], 31);
    }

    /// The labels of a frame by a pass over every kept point in the order
    /// they came: the definition the tiled cloud is checked against.
    fn labels_by_brute_force(
        kept: &[(Vec3, u8)],
        grid_from_world: &Affine3A,
        g: &GridSpec,
        ego: &EgoBox,
    ) -> Vec<u8> {
        let mut labels = vec![FREE; g.len()];
        let mut best_d2 = vec![f32::INFINITY; g.len()];
        for &(p, l) in kept {
            let p = grid_from_world.transform_point3(p);
            if p.cmpge(ego.min_m).all() && p.cmple(ego.max_m).all() {
                continue;
            }
            if let Some(v) = g.index_of(p) {
                let d2 = p.distance_squared(g.center_m(v));
                if d2 < best_d2[g.flat(v)] {
                    (best_d2[g.flat(v)], labels[g.flat(v)]) = (d2, l);
                }
            }
        }
        labels
    }

    #[test]
    fn the_finished_cloud_labels_as_every_kept_point_does_and_holds_no_slack() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let g = GridSpec::default();
        let ego = EgoBox::default();
        let mut builder = CloudBuilder::default();
        // frames of points over +-60 m (many tiles, and beyond the grid), with
        // repeats of earlier points that the lattice must drop
        let mut kept: Vec<(Vec3, u8)> = Vec::new();
        let mut cells = HashSet::new();
        for _ in 0..20 {
            let mut pts: Vec<Vec3> = (0..3000)
                .map(|_| {
                    Vec3::new(
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-3.0..5.0),
                    )
                })
                .collect();
            if let Some(&(p, _)) = kept.first() {
                pts.push(p + Vec3::splat(1e-4));
            }
            let labels: Vec<u8> = (0..pts.len()).map(|_| rng.random_range(1..13)).collect();
            for (p, &l) in pts.iter().zip(&labels) {
                if cells.insert(dedup_cell(*p)) {
                    kept.push((*p, l));
                }
            }
            builder.add(&pts, &labels);
        }
        assert_eq!(builder.len(), kept.len());
        let cloud = builder.finish();
        assert_eq!(cloud.len(), kept.len());
        // nothing kept beyond the points and labels themselves
        assert_eq!(cloud.buffer_bytes(), kept.len() * 13);
        for k in 0..6 {
            let grid_from_world = Affine3A::from_rotation_translation(
                glam::Quat::from_rotation_z(0.7 * k as f32),
                Vec3::new(-9.0 * k as f32, 4.0 * k as f32 - 10.0, 0.5),
            );
            let want = labels_by_brute_force(&kept, &grid_from_world, &g, &ego);
            assert!(want.iter().filter(|&&l| l != FREE).count() > 100, "{k}");
            assert_eq!(
                cloud.labels_for_frame(&grid_from_world, &g, &ego, &[]),
                want,
                "{k}"
            );
        }
    }

    #[test]
    fn agreement_of_identical_and_disjoint() {
        assert_eq!(agreement(&[0, 1, 2], &[0, 1, 2]), (1.0, 1.0));
        assert_eq!(agreement(&[1, 0], &[0, 1]).0, 0.0);
        assert_eq!(agreement(&[1, 3], &[1, 4]), (1.0, 0.5));
    }
}
