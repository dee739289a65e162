//! The scene: the static world in one BVH, its lighting and its walking route.

use crate::actors::Actor;
use crate::bvh::TriangleBvh;
use crate::layout::{self, HALF_EXTENT_M};
use crate::lighting::SceneLighting;
use crate::mesh::{Mesh, Surface};
use crate::rng;
use crate::scene_type::{Lighting, SceneType};
use crate::sun_grid::SunGrid;
use crate::world::WorldAt;
use glam::{Vec2, Vec3};

/// Errors of scene construction.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene mesh is invalid: {0}")]
    Mesh(String),
}

/// A ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray (m).
    pub range_m: f32,
    /// Hit point in the world frame (m).
    pub point_m: Vec3,
    /// Unit surface normal in the world frame, facing the ray's origin.
    pub normal: Vec3,
    /// What was hit.
    pub surface: Surface,
}

/// A generated scene: a pure function of (type, lighting, seed).
#[derive(Debug)]
pub struct Scene {
    pub scene_type: SceneType,
    pub lighting_kind: Lighting,
    pub seed: u64,
    /// All static triangles with their semantics.
    pub mesh: Mesh,
    pub lighting: SceneLighting,
    /// The walking route in the world x-y plane.
    pub route_m: Vec<Vec2>,
    /// The obstacle-free corridor the route runs in: its centre line's y
    /// (m; the route is off it by up to its half width less
    /// [`layout::ROUTE_CLEARANCE_M`]) and its half width (m).
    pub corridor_centre_y_m: f32,
    pub corridor_half_width_m: f32,
    /// Moving actors (the world at t: [`crate::world::WorldAt`]).
    pub actors: Vec<Actor>,
    /// Phases of the terrain relief (see [`layout::terrain_height_m`]).
    pub terrain_phases: [f32; 3],
    /// The ground tiles' smooth shading normals, on scenes with relief.
    pub ground_normals: Option<crate::ground_normals::GroundNormals>,
    /// The ground tiles, to look up the ground mesh's height; None for a
    /// scene built from a mesh of its own.
    pub ground_tiles: Option<crate::ground_tiles::GroundTiles>,
    bvh: TriangleBvh,
    /// The static lamps' shadow cube maps, cast on first use.
    lamp_maps: std::sync::OnceLock<Vec<crate::lamp_shadow::LampDepthMap>>,
    /// The static triangles along the sun's rays, built on first use.
    sun_grid: std::sync::OnceLock<SunGrid>,
}

impl Scene {
    /// Builds the scene of (type, lighting, seed).
    pub fn generate(
        scene_type: SceneType,
        lighting: Lighting,
        seed: u64,
    ) -> Result<Scene, SceneError> {
        let mut r = rng::stream(
            seed,
            &[
                rng::purpose("scene"),
                rng::purpose(scene_type.name()),
                lighting as u64,
            ],
        );
        let out = layout::build(scene_type, lighting, &mut r);
        let mut scene = Self::from_mesh(
            scene_type,
            lighting,
            seed,
            out.mesh,
            out.lighting,
            out.route_m,
            out.corridor_half_width_m,
        )?;
        scene.corridor_centre_y_m = out.corridor_centre_y_m;
        scene.actors = out.actors;
        scene.terrain_phases = out.terrain_phases;
        scene.ground_normals = crate::ground_normals::GroundNormals::new(
            scene_type,
            out.terrain_phases,
            out.ground_triangles.clone(),
            &scene.mesh,
        );
        scene.ground_tiles = crate::ground_tiles::GroundTiles::new(out.ground_triangles);
        Ok(scene)
    }

    /// Height of the terrain relief at (x, y) (m): the ground actors walk on,
    /// without curbs and objects.
    pub fn terrain_height_m(&self, x: f32, y: f32) -> f32 {
        layout::terrain_height_m(self.scene_type, self.terrain_phases, x, y)
    }

    /// Height (m) at (x, y) of the ground's triangles as they are rendered
    /// ([`crate::ground_tiles::GroundTiles::height_m`]: the relief between
    /// its 2 m tiles' corners made flat), without curbs and objects; where
    /// the scene has no tiles there (beyond its square, where fences reach),
    /// the tiles the relief would give ([`crate::ground_tiles::height_from_relief_m`]).
    pub fn ground_mesh_height_m(&self, x: f32, y: f32) -> f32 {
        self.ground_tiles
            .as_ref()
            .and_then(|g| g.height_m(&self.mesh, x, y))
            .unwrap_or_else(|| {
                crate::ground_tiles::height_from_relief_m(
                    self.scene_type,
                    self.terrain_phases,
                    x,
                    y,
                )
            })
    }

    /// The shadow cube maps of `lighting.lamps` (static geometry only), with
    /// `face` texels per face side; cast on the first call, whose `face` holds
    /// for the scene's lifetime. The maps are kept once made, by this call or
    /// by [`Scene::lamp_depth_maps_with`], whichever comes first.
    pub fn lamp_depth_maps(&self, face: u32) -> &[crate::lamp_shadow::LampDepthMap] {
        self.lamp_depth_maps_with(face, |scene, face| {
            scene
                .lighting
                .lamps
                .iter()
                .map(|l| crate::lamp_shadow::LampDepthMap::build(scene, l.position_m, face))
                .collect()
        })
    }

    /// [`Scene::lamp_depth_maps`], made by `build(scene, face)` on the first
    /// call (one map per lamp of `lighting.lamps`, in order): the renderer
    /// rasterizes them instead of casting their rays.
    pub fn lamp_depth_maps_with(
        &self,
        face: u32,
        build: impl FnOnce(&Scene, u32) -> Vec<crate::lamp_shadow::LampDepthMap>,
    ) -> &[crate::lamp_shadow::LampDepthMap] {
        self.lamp_maps.get_or_init(|| build(self, face))
    }

    /// The point at `x_m` on the corridor's centre line: a fixed spot for
    /// tests and benches, whichever way and how far off it the route runs
    /// (the route's points 0..=8 lay at x = -30 + 7.5 k on it before).
    pub fn corridor_point_m(&self, x_m: f32) -> Vec2 {
        Vec2::new(x_m, self.corridor_centre_y_m)
    }

    /// The horizontal distance (m) from `p_m` (world x, y) to the nearest
    /// actor's origin at `t_s`, on flat ground; infinite without actors.
    pub fn nearest_actor_m(&self, p_m: Vec2, t_s: f64) -> f32 {
        self.actors
            .iter()
            .map(|a| {
                a.placement(t_s, &|_, _| 0.0)
                    .0
                    .translation
                    .truncate()
                    .distance(p_m)
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// The world at time `t_s`: static geometry plus the actors placed at t.
    pub fn at(&self, t_s: f64) -> WorldAt<'_> {
        WorldAt::new(self, t_s)
    }

    /// Wraps an existing mesh (used by tests and asset import); the corridor
    /// is centred on the route.
    pub fn from_mesh(
        scene_type: SceneType,
        lighting_kind: Lighting,
        seed: u64,
        mesh: Mesh,
        lighting: SceneLighting,
        route_m: Vec<Vec2>,
        corridor_half_width_m: f32,
    ) -> Result<Scene, SceneError> {
        if mesh.triangles.is_empty() {
            return Err(SceneError::Mesh("no triangles".into()));
        }
        let bvh = TriangleBvh::build(&mesh.triangles_m());
        Ok(Scene {
            scene_type,
            lighting_kind,
            seed,
            mesh,
            lighting,
            corridor_centre_y_m: route_m.first().map_or(0.0, |p| p.y),
            route_m,
            corridor_half_width_m,
            actors: Vec::new(),
            terrain_phases: [0.0; 3],
            ground_normals: None,
            ground_tiles: None,
            bvh,
            lamp_maps: Default::default(),
            sun_grid: Default::default(),
        })
    }

    /// Places `count` copies of an imported asset on free ground beside the
    /// route (3-25 m from the corridor, random yaw), each with its own instance
    /// id; rebuilds the BVH. Fails when no free spot is found.
    pub fn place_asset(
        &mut self,
        asset: &crate::gltf_import::Asset,
        count: u32,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Result<(), SceneError> {
        use rand::Rng;
        let radius = asset
            .mesh
            .vertices_m
            .iter()
            .map(|v| v.truncate().length())
            .fold(0.0f32, f32::max);
        let route_y = self.corridor_centre_y_m;
        let next_instance = self
            .mesh
            .surfaces
            .iter()
            .map(|s| s.instance)
            .max()
            .unwrap_or(0)
            .max(40_000)
            + 1;
        let mut placed = 0u32;
        let mut tries = 0;
        while placed < count {
            tries += 1;
            if tries > 200 * count.max(1) {
                return Err(SceneError::Mesh(format!(
                    "no free ground for asset '{}' ({placed} of {count} placed)",
                    asset.name
                )));
            }
            let x = rng.random_range(-40.0..40.0f32);
            let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let y = route_y
                + side * (self.corridor_half_width_m + radius + rng.random_range(0.5..25.0f32));
            // free ground under the centre and the footprint's corners, all at one height
            let probes = [
                (0.0, 0.0),
                (radius, 0.0),
                (-radius, 0.0),
                (0.0, radius),
                (0.0, -radius),
            ];
            let mut heights = Vec::new();
            for (dx, dy) in probes {
                match self.cast_ray(Vec3::new(x + dx, y + dy, 60.0), Vec3::NEG_Z, 120.0) {
                    Some(h)
                        if matches!(
                            h.surface.class,
                            crate::Class::Terrain
                                | crate::Class::Sidewalk
                                | crate::Class::DriveableSurface
                        ) =>
                    {
                        heights.push(h.point_m.z)
                    }
                    _ => break,
                }
            }
            if heights.len() < probes.len() || heights.iter().any(|z| (z - heights[0]).abs() > 0.3)
            {
                continue;
            }
            let yaw = rng.random_range(0.0..std::f32::consts::TAU);
            let place = glam::Affine3A::from_rotation_translation(
                glam::Quat::from_rotation_z(yaw),
                Vec3::new(x, y, heights[0]),
            );
            let inst = next_instance + placed as u16;
            for (t, s) in asset.mesh.triangles.iter().zip(&asset.mesh.surfaces) {
                let v = |i: u32| place.transform_point3(asset.mesh.vertices_m[i as usize]);
                self.mesh.add_triangle(
                    v(t[0]),
                    v(t[1]),
                    v(t[2]),
                    Surface {
                        instance: inst,
                        ..*s
                    },
                );
            }
            placed += 1;
        }
        self.bvh = TriangleBvh::build(&self.mesh.triangles_m());
        self.lamp_maps = Default::default();
        self.sun_grid = Default::default();
        Ok(())
    }

    /// Half the side of the square scene (m).
    pub fn half_extent_m(&self) -> f32 {
        HALF_EXTENT_M
    }

    /// The normal to shade static triangle `triangle` with at its point
    /// `p_m`, given its facet normal `facet` (unit, facing the viewer): the
    /// ground tiles' smooth normal on scenes with relief
    /// ([`crate::ground_normals`]), turned to the facet's side; else the facet's.
    #[inline]
    pub fn shading_normal(&self, triangle: usize, p_m: Vec3, facet: Vec3) -> Vec3 {
        match self
            .ground_normals
            .as_ref()
            .and_then(|g| g.normal(triangle, p_m))
        {
            Some(n) if n.dot(facet) < 0.0 => -n,
            Some(n) => n,
            None => facet,
        }
    }

    /// Casts a ray (unit `dir`) from `origin_m` up to `max_range_m`; both
    /// faces of a triangle count. The normal is the shading normal
    /// ([`Scene::shading_normal`]).
    pub fn cast_ray(&self, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> Option<Hit> {
        let hit = self.bvh.cast(origin_m, dir, max_range_m)?;
        let tri = hit.triangle as usize;
        let mut n = hit.normal.normalize_or_zero();
        if n.dot(dir) > 0.0 {
            n = -n;
        }
        let point_m = origin_m + dir * hit.t;
        Some(Hit {
            range_m: hit.t,
            point_m,
            normal: self.shading_normal(tri, point_m, n),
            surface: self.mesh.surfaces[tri],
        })
    }

    /// True when a ray (unit `dir`) hits a static triangle within `max_range_m`.
    pub fn occluded_ray(&self, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> bool {
        self.bvh.occluded(origin_m, dir, max_range_m)
    }

    /// [`Scene::occluded_ray`] trying first the triangles that blocked an
    /// earlier ray (`hint`, kept by the caller; see
    /// [`TriangleBvh::occluded_hinted`]).
    pub fn occluded_ray_hinted(
        &self,
        origin_m: Vec3,
        dir: Vec3,
        max_range_m: f32,
        hint: &mut u32,
    ) -> bool {
        self.bvh.occluded_hinted(origin_m, dir, max_range_m, hint)
    }

    /// True when a static triangle blocks the ray from `origin_m` towards the
    /// sun (`lighting.sun_direction`) within `max_range_m`: the BVH's answer
    /// (to float rounding at triangle edges) from the sun grid, built on the
    /// first call for the sun of that time. Should `lighting.sun_direction`
    /// change later, the BVH answers (the same, slower).
    pub fn occluded_towards_sun(&self, origin_m: Vec3, max_range_m: f32) -> bool {
        let sun = self.lighting.sun_direction;
        let grid = self
            .sun_grid
            .get_or_init(|| SunGrid::build(&self.mesh.triangles_m(), sun));
        match grid.built_for == sun {
            true => grid.occluded(origin_m, max_range_m),
            false => self.bvh.occluded(origin_m, sun, max_range_m),
        }
    }

    /// True when the segment from `a_m` to `b_m` is blocked (shadow and visibility tests).
    pub fn occluded(&self, a_m: Vec3, b_m: Vec3) -> bool {
        let d = b_m - a_m;
        let len = d.length();
        if len <= 1e-4 {
            return false;
        }
        self.bvh.occluded(a_m, d / len, len)
    }

    /// Height of the walkable ground under (x, y), found by a ray cast down from
    /// `from_z_m` (so canopies above the robot are ignored). Falls back to the terrain.
    pub fn ground_height_m(&self, x: f32, y: f32, from_z_m: f32) -> f32 {
        match self.cast_ray(Vec3::new(x, y, from_z_m), Vec3::NEG_Z, 30.0) {
            Some(h) => h.point_m.z,
            None => from_z_m - 30.0,
        }
    }

    /// A stable digest of the scene's geometry and labels (FNV-1a over the bytes).
    pub fn digest(&self) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for v in &self.mesh.vertices_m {
            for c in v.to_array() {
                eat(&c.to_le_bytes());
            }
        }
        for (t, s) in self.mesh.triangles.iter().zip(&self.mesh.surfaces) {
            for i in t {
                eat(&i.to_le_bytes());
            }
            eat(&[s.class.id()]);
            eat(&s.material.to_le_bytes());
            eat(&s.instance.to_le_bytes());
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::class::Class;
    use std::collections::BTreeSet;

    #[test]
    fn same_seed_same_scene_other_seed_other_scene() {
        let a = Scene::generate(SceneType::Forest, Lighting::Day, 3).unwrap();
        let b = Scene::generate(SceneType::Forest, Lighting::Day, 3).unwrap();
        let c = Scene::generate(SceneType::Forest, Lighting::Day, 4).unwrap();
        assert_eq!(a.digest(), b.digest());
        assert_ne!(a.digest(), c.digest());
    }

    #[test]
    fn every_type_has_its_classes_and_all_twelve_appear() {
        use Class::*;
        let expected: [(SceneType, &[Class]); 6] = [
            (
                SceneType::Campus,
                &[
                    Sidewalk,
                    Terrain,
                    Building,
                    Bicycle,
                    Vegetation,
                    Manmade,
                    Pillar,
                    Car,
                    DriveableSurface,
                    Pedestrian,
                ],
            ),
            (
                SceneType::UrbanStreet,
                &[
                    DriveableSurface,
                    Sidewalk,
                    Car,
                    Motorcycle,
                    Barrier,
                    Pillar,
                    Building,
                    Pedestrian,
                    Bicycle,
                    Manmade,
                ],
            ),
            (
                SceneType::Residential,
                &[
                    Building,
                    Vegetation,
                    Car,
                    Manmade,
                    Sidewalk,
                    DriveableSurface,
                    Terrain,
                ],
            ),
            (
                SceneType::GreenSpace,
                &[Terrain, Vegetation, Sidewalk, Manmade, Pedestrian],
            ),
            (
                SceneType::Rural,
                &[Terrain, Building, Barrier, DriveableSurface, Pillar],
            ),
            (SceneType::Forest, &[Terrain, Vegetation]),
        ];
        let mut all = BTreeSet::new();
        for (t, classes) in expected {
            let s = Scene::generate(t, Lighting::Day, 11).unwrap();
            let present: BTreeSet<Class> = s.mesh.surfaces.iter().map(|x| x.class).collect();
            for c in classes {
                assert!(present.contains(c), "{t}: missing {}", c.name());
            }
            all.extend(present);
        }
        assert_eq!(all.len(), 12);
    }

    #[test]
    fn route_corridor_is_walkable_ground() {
        for t in SceneType::ALL {
            let s = Scene::generate(t, Lighting::Night, 5).unwrap();
            for p in &s.route_m {
                let hit = s
                    .cast_ray(Vec3::new(p.x, p.y, 3.0), Vec3::NEG_Z, 10.0)
                    .unwrap();
                assert!(
                    matches!(
                        hit.surface.class,
                        Class::DriveableSurface | Class::Sidewalk | Class::Terrain
                    ),
                    "{t}: route point {p} stands on {}",
                    hit.surface.class.name()
                );
            }
        }
    }

    #[test]
    fn routes_run_either_way_off_the_corridors_centre_line() {
        // the urban street's road is |y| < 4 m, its route on the sidewalk at
        // y = 5.8 m: walking +x the road is on the robot's right, walking -x
        // on its left, so its voxels sit on the other side of the label grid
        let (mut ways, mut offsets) = ([0, 0], Vec::new());
        for seed in 0..24 {
            let s = Scene::generate(SceneType::UrbanStreet, Lighting::Day, seed).unwrap();
            let (first, last) = (s.route_m[0], *s.route_m.last().unwrap());
            assert_eq!(first.x.abs(), 30.0, "seed {seed}");
            assert_eq!(last.x, -first.x, "seed {seed}");
            assert!(s.route_m.windows(2).all(|w| w[0].y == w[1].y));
            let heading = (last - first).normalize();
            let left = Vec2::new(-heading.y, heading.x);
            let mid = s.route_m[s.route_m.len() / 2];
            let road_side = (Vec2::new(mid.x, 0.0) - mid).dot(left).signum();
            let reversed = first.x > 0.0;
            assert_eq!(road_side, if reversed { 1.0 } else { -1.0 });
            ways[usize::from(reversed)] += 1;
            // off the corridor's centre line, inside its edges
            let off = first.y - s.corridor_centre_y_m;
            assert!(
                off.abs() <= s.corridor_half_width_m - layout::ROUTE_CLEARANCE_M,
                "seed {seed}: {off} m off the corridor's centre"
            );
            offsets.push(off);
            // the same seed walks the same way
            let again = Scene::generate(SceneType::UrbanStreet, Lighting::Day, seed).unwrap();
            assert_eq!(again.route_m, s.route_m);
        }
        assert!(ways[0] >= 6 && ways[1] >= 6, "{ways:?} of 24 each way");
        // the offsets spread over the room there is (0.5 m either way here)
        let (lo, hi) = offsets
            .iter()
            .fold((0.0f32, 0.0f32), |(l, h), &o| (l.min(o), h.max(o)));
        assert!(lo < -0.3 && hi > 0.3, "offsets {lo}..{hi}");
    }

    #[test]
    fn barriers_stand_in_the_relief_not_sunk_into_it() {
        // fence posts stand on the ground at their own places, 0.1 m deep
        // (level fences had sunk up to 0.55 m into the rural relief)
        for t in [SceneType::Rural, SceneType::Forest, SceneType::GreenSpace] {
            for seed in 0..3 {
                let s = Scene::generate(t, Lighting::Day, seed).unwrap();
                let mut barriers = 0;
                for (tri, surface) in s.mesh.triangles.iter().zip(&s.mesh.surfaces) {
                    if surface.class != Class::Barrier {
                        continue;
                    }
                    barriers += 1;
                    for &v in tri {
                        let p = s.mesh.vertices_m[v as usize];
                        let depth = s.ground_mesh_height_m(p.x, p.y) - p.z;
                        assert!(depth < 0.13, "{t} seed {seed}: {p} is {depth} m deep");
                    }
                }
                assert!(barriers > 0 || t == SceneType::Forest, "{t}: no barriers");
            }
        }
    }

    #[test]
    fn the_parking_car_swings_in_clear_of_the_parked_cars() {
        // the urban street's car that parks during the sequence: over its
        // whole drive no vertex of it enters a parked car's box (the parked
        // cars stand along x, so their boxes are their vertices' bounds)
        for seed in 0..100 {
            let s = Scene::generate(SceneType::UrbanStreet, Lighting::Day, seed).unwrap();
            let mut parked: std::collections::BTreeMap<u16, (Vec3, Vec3)> = Default::default();
            for (tri, surface) in s.mesh.triangles.iter().zip(&s.mesh.surfaces) {
                if surface.class == Class::Car {
                    let b = parked
                        .entry(surface.instance)
                        .or_insert((Vec3::INFINITY, Vec3::NEG_INFINITY));
                    for &v in tri {
                        let p = s.mesh.vertices_m[v as usize];
                        *b = (b.0.min(p), b.1.max(p));
                    }
                }
            }
            let Some(car) = s.actors.iter().find(|a| {
                a.kind == "car" && matches!(a.trajectory, crate::actors::Trajectory::Keys(_))
            }) else {
                panic!("seed {seed}: no parking car");
            };
            let mesh = &car.poses[0].0;
            for k in 0..=400 {
                let t = k as f64 * 0.1;
                let (pose, _) = car.placement(t, &|x, y| s.ground_mesh_height_m(x, y));
                for v in &mesh.vertices_m {
                    let p = pose.transform_point3(*v);
                    for (inst, (lo, hi)) in &parked {
                        let inside = p.cmpgt(*lo + Vec3::splat(0.01)).all()
                            && p.cmplt(*hi - Vec3::splat(0.01)).all();
                        assert!(!inside, "seed {seed}: at {t} s the parking car is inside parked car {inst} at {p}");
                    }
                }
            }
        }
    }

    #[test]
    fn ray_hits_ground_at_exact_range() {
        let s = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 1).unwrap();
        // the road is flat at z = 0 between the sidewalks: straight down from
        // 2 m, every ray that meets no car meets the road at 2 m
        let mut road = 0;
        for k in 0..40 {
            let h = s
                .cast_ray(Vec3::new(-19.5 + k as f32, 0.3, 2.0), Vec3::NEG_Z, 10.0)
                .unwrap();
            if h.surface.class == Class::Car {
                continue;
            }
            assert_eq!(h.surface.class, Class::DriveableSurface, "x {k}");
            assert!((h.range_m - 2.0).abs() < 1e-4, "{}", h.range_m);
            assert!(h.normal.z > 0.99);
            road += 1;
        }
        assert!(road >= 30, "{road} of 40 rays on the road");
    }
}
