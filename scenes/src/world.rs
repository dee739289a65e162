//! The world at one instant: the static BVH plus every actor placed at t.

use crate::actors::Actor;
use crate::lighting::SceneLighting;
use crate::mesh::Surface;
use crate::scene::{Hit, Scene};
use glam::{Affine3A, Vec3};
use std::borrow::Cow;

/// An actor placed at one time.
#[derive(Clone, Copy, Debug)]
pub struct Placed {
    /// Index into `Scene::actors`.
    pub actor: usize,
    pub pose: usize,
    pub world_from_actor: Affine3A,
    pub actor_from_world: Affine3A,
    pub center_m: Vec3,
    pub radius_m: f32,
}

impl Placed {
    /// True when a ray (unit `dir`) hits this actor within `max_range_m`:
    /// a test against its bounding sphere, then its BVH.
    fn occludes(&self, scene: &Scene, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> bool {
        let oc = self.center_m - origin_m;
        let along = oc.dot(dir);
        if along + self.radius_m < 0.0
            || along - self.radius_m > max_range_m
            || oc.length_squared() - along * along > self.radius_m * self.radius_m
        {
            return false;
        }
        let (_, bvh) = &scene.actors[self.actor].poses[self.pose];
        bvh.occluded(
            self.actor_from_world.transform_point3(origin_m),
            self.actor_from_world.transform_vector3(dir),
            max_range_m,
        )
    }
}

/// The scene at time `t_s`.
#[derive(Debug)]
pub struct WorldAt<'a> {
    pub scene: &'a Scene,
    pub t_s: f64,
    pub placed: Vec<Placed>,
    /// The scene's lighting with the actors' lights at t (world frame)
    /// appended to its lamps: `lighting.lamps[..scene.lighting.lamps.len()]`
    /// are the static lamps.
    pub lighting: Cow<'a, SceneLighting>,
}

/// A hit in the world at t: which actor it was on, if any.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldHit {
    pub hit: Hit,
    /// Index into `Scene::actors` for hits on a moving actor.
    pub actor: Option<usize>,
}

impl<'a> WorldAt<'a> {
    /// Places every actor at `t_s`.
    pub fn new(scene: &'a Scene, t_s: f64) -> WorldAt<'a> {
        // the ground as meshed and seen, so that feet and wheels touch it
        let terrain = |x: f32, y: f32| scene.ground_mesh_height_m(x, y);
        let placed = scene
            .actors
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let (w, pose) = a.placement(t_s, &terrain);
                Placed {
                    actor: i,
                    pose,
                    world_from_actor: w,
                    actor_from_world: w.inverse(),
                    center_m: w.translation.into(),
                    radius_m: a.radius_m,
                }
            })
            .collect::<Vec<Placed>>();
        let mut lighting = Cow::Borrowed(&scene.lighting);
        for p in &placed {
            let lights = &scene.actors[p.actor].lights;
            if !lights.is_empty() {
                let l = lighting.to_mut();
                l.lamps
                    .extend(lights.iter().map(|x| x.transformed(&p.world_from_actor)));
            }
        }
        WorldAt {
            scene,
            t_s,
            placed,
            lighting,
        }
    }

    /// True when lamp `i` of [`Self::lighting`] is one of the scene's static lamps.
    pub fn is_static_lamp(&self, i: usize) -> bool {
        i < self.scene.lighting.lamps.len()
    }

    /// Closest hit of a ray (unit `dir`) against the static scene and the actors.
    pub fn cast_ray(&self, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> Option<WorldHit> {
        let mut best = self
            .scene
            .cast_ray(origin_m, dir, max_range_m)
            .map(|hit| WorldHit { hit, actor: None });
        for p in &self.placed {
            let limit = best.map_or(max_range_m, |b| b.hit.range_m);
            // bounding sphere test
            let oc = p.center_m - origin_m;
            let along = oc.dot(dir);
            if along + p.radius_m < 0.0
                || along - p.radius_m > limit
                || oc.length_squared() - along * along > p.radius_m * p.radius_m
            {
                continue;
            }
            let actor: &Actor = &self.scene.actors[p.actor];
            let (mesh, bvh) = &actor.poses[p.pose];
            let o = p.actor_from_world.transform_point3(origin_m);
            let d = p.actor_from_world.transform_vector3(dir);
            if let Some(h) = bvh.cast(o, d, limit) {
                let tri = h.triangle as usize;
                let mut n = p
                    .world_from_actor
                    .transform_vector3(h.normal)
                    .normalize_or_zero();
                if n.dot(dir) > 0.0 {
                    n = -n;
                }
                let surface: Surface = mesh.surfaces[tri];
                best = Some(WorldHit {
                    hit: Hit {
                        range_m: h.t,
                        point_m: origin_m + dir * h.t,
                        normal: n,
                        surface,
                    },
                    actor: Some(p.actor),
                });
            }
        }
        best
    }

    /// True when a ray (unit `dir`) hits anything, static or actor, within
    /// `max_range_m`: an any-hit query (shadow rays), cheaper than [`Self::cast_ray`].
    pub fn occluded(&self, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> bool {
        self.scene.occluded_ray(origin_m, dir, max_range_m)
            || self.occluded_by_actors(origin_m, dir, max_range_m)
    }

    /// True when the ray from `origin_m` towards the sun hits the static
    /// scene (its sun grid) or an actor within `max_range_m`.
    pub fn occluded_towards_sun(&self, origin_m: Vec3, max_range_m: f32) -> bool {
        self.scene.occluded_towards_sun(origin_m, max_range_m)
            || self.occluded_by_actors(origin_m, self.lighting.sun_direction, max_range_m)
    }

    /// True when a ray (unit `dir`) hits an actor within `max_range_m`.
    pub fn occluded_by_actors(&self, origin_m: Vec3, dir: Vec3, max_range_m: f32) -> bool {
        self.placed
            .iter()
            .any(|p| p.occludes(self.scene, origin_m, dir, max_range_m))
    }

    /// [`WorldAt::occluded_by_actors`] over the placed actors `which` only
    /// (indices into `placed`).
    pub fn occluded_by_some_actors(
        &self,
        which: &[u16],
        origin_m: Vec3,
        dir: Vec3,
        max_range_m: f32,
    ) -> bool {
        which
            .iter()
            .any(|&k| self.placed[k as usize].occludes(self.scene, origin_m, dir, max_range_m))
    }

    /// The placed actors whose bounding spheres come within `radius_m` of
    /// the segment from `a_m` to `b_m`: every actor that a ray from a point
    /// within `radius_m` of `a_m` towards `b_m`, ending there or before, can hit.
    pub fn actors_near_segment(&self, a_m: Vec3, b_m: Vec3, radius_m: f32) -> Vec<u16> {
        let ab = b_m - a_m;
        let len2 = ab.length_squared();
        (0..self.placed.len() as u16)
            .filter(|&k| {
                let p = &self.placed[k as usize];
                let u = if len2 > 0.0 {
                    ((p.center_m - a_m).dot(ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let reach = p.radius_m + radius_m;
                (a_m + ab * u).distance_squared(p.center_m) <= reach * reach
            })
            .collect()
    }

    /// Every actor triangle in the world frame with its surface, for voxelization.
    pub fn actor_triangles(&self) -> impl Iterator<Item = ([Vec3; 3], Surface)> + '_ {
        self.placed.iter().flat_map(move |p| {
            let (mesh, _) = &self.scene.actors[p.actor].poses[p.pose];
            (0..mesh.triangles.len()).map(move |i| {
                (
                    mesh.triangle_m(i)
                        .map(|v| p.world_from_actor.transform_point3(v)),
                    mesh.surfaces[i],
                )
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actors::walking_pedestrian;
    use crate::class::Class;
    use crate::{Lighting, SceneType};
    use glam::Vec2;

    #[test]
    fn rays_see_actors_where_they_are_at_t() {
        let mut s = Scene::generate(SceneType::GreenSpace, Lighting::Day, 3).unwrap();
        s.actors.clear();
        // walks along x from (30, 30) to (40, 30) at 1 m/s, well away from static objects? ray from above
        s.actors.push(walking_pedestrian(
            900,
            Vec2::new(30.0, 30.0),
            Vec2::new(40.0, 30.0),
            1.0,
            0.0,
            0.0,
            crate::objects::PEDESTRIAN_HEIGHT_M,
        ));
        let ground = s.terrain_height_m(35.0, 30.0);
        let down = |w: &WorldAt| w.cast_ray(Vec3::new(35.0, 30.0, ground + 5.0), Vec3::NEG_Z, 10.0);
        let at5 = WorldAt::new(&s, 5.0);
        let h = down(&at5).unwrap();
        assert_eq!(h.actor, Some(0));
        assert_eq!(h.hit.surface.class, Class::Pedestrian);
        assert!(h.hit.range_m < 5.0 - 1.5, "{}", h.hit.range_m);
        // at t = 0 the pedestrian is 5 m away: the ray reaches whatever is below
        let at0 = WorldAt::new(&s, 0.0);
        assert_ne!(down(&at0).map(|h| h.actor), Some(Some(0)));
        // the any-hit query sees the pedestrian too: a ray from its side ending
        // before the ground is blocked at t = 5 only
        let side = |w: &WorldAt| w.occluded(Vec3::new(35.0, 27.0, ground + 1.0), Vec3::Y, 6.0);
        assert!(side(&at5));
        assert!(!side(&at0));
        assert!(at0
            .cast_ray(Vec3::new(35.0, 27.0, ground + 1.0), Vec3::Y, 6.0)
            .is_none());
    }

    #[test]
    fn occluded_agrees_with_cast_ray() {
        let s = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 4).unwrap();
        let w = WorldAt::new(&s, 3.0);
        let mut r = crate::rng::stream(7, &[1]);
        use rand::Rng;
        let p = s.corridor_point_m(0.0);
        let (mut blocked, n) = (0, 2000);
        for _ in 0..n {
            let o = Vec3::new(
                p.x + r.random_range(-20.0..20.0),
                p.y + r.random_range(-20.0..20.0),
                s.terrain_height_m(p.x, p.y) + r.random_range(0.2..6.0),
            );
            let d = Vec3::new(
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            )
            .normalize_or(Vec3::Z);
            let range = r.random_range(1.0..60.0);
            let hit = w.cast_ray(o, d, range).is_some();
            assert_eq!(w.occluded(o, d, range), hit, "{o} {d} {range}");
            blocked += hit as usize;
        }
        // both outcomes occur
        assert!(blocked > n / 10 && blocked < n * 9 / 10, "{blocked}");
    }

    #[test]
    fn the_actors_near_a_segment_are_all_that_its_rays_can_hit() {
        // the urban street at night: pedestrians and cars on and beside the road
        let s = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 3).unwrap();
        let w = WorldAt::new(&s, 4.0);
        assert!(w.placed.len() > 3, "{}", w.placed.len());
        let mut r = crate::rng::stream(9, &[2]);
        use rand::Rng;
        let (mut hits, mut culled) = (0, 0);
        for _ in 0..300 {
            // a "tile": a sphere near an actor, and a "lamp" somewhere around
            let near = &w.placed[r.random_range(0..w.placed.len())];
            let c = near.center_m
                + Vec3::new(
                    r.random_range(-4.0..4.0),
                    r.random_range(-4.0..4.0),
                    r.random_range(-1.0..1.0),
                );
            let radius = r.random_range(0.05..1.5);
            let lamp = c + Vec3::new(
                r.random_range(-15.0..15.0),
                r.random_range(-15.0..15.0),
                r.random_range(0.5..8.0),
            );
            let which = w.actors_near_segment(c, lamp, radius);
            culled += w.placed.len() - which.len();
            for _ in 0..20 {
                // a point within `radius` of c, its ray towards the lamp
                let off = Vec3::new(
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                )
                .clamp_length_max(1.0);
                let p = c + off * radius;
                let (dir, len) = ((lamp - p).normalize(), (lamp - p).length());
                let all = w.occluded_by_actors(p, dir, len);
                assert_eq!(w.occluded_by_some_actors(&which, p, dir, len), all);
                hits += usize::from(all);
            }
        }
        // rays were blocked and most actors were left out
        assert!(hits > 100, "{hits}");
        assert!(culled > 300 * w.placed.len() / 2, "{culled}");
    }
}
