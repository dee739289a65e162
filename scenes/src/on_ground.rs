//! Objects standing on uneven ground: a parked car tilts with the ground
//! under its wheels, a bench stays level on legs that reach down to it.
//!
//! Set down level at the ground point under its centre, the rural scene's
//! parked car (relief slopes up to 14 %) had a wheel up to 0.13 m in the
//! ground or above it (0.19 m the worst of 120 test placements on that
//! relief); a bench on the forest's relief (up to 21 %) had a leg 0.17 m
//! short of the ground.

use crate::material::{ids, MaterialId};
use crate::mesh::Mesh;
use crate::objects::{
    self, CarSize, BENCH_LEG_HALF_DEPTH_M, BENCH_LEG_HALF_WIDTH_M, BENCH_LEG_X_M, WHEEL_XY_M,
};
use glam::{Affine3A, Quat, Vec2, Vec3};

/// The ground height (m) at a point (x, y) of the world.
pub type GroundZ<'a> = &'a dyn Fn(f32, f32) -> f32;

/// Where a car at `xy` heading `yaw_rad` stands on the ground `ground_z`
/// gives: its body on the plane fitted (least squares) through the ground
/// under its four wheels, centred at their mean height and pitched and
/// rolled with the plane's slopes; each wheel moved along the body's up by
/// the ground's departure from that plane under it (the suspension taking
/// up the ground's twist: a quarter of the difference between the sums of
/// the two diagonals' heights, with opposite signs on the two).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarStance {
    pub world_from_car: Affine3A,
    /// Per wheel of [`WHEEL_XY_M`], its travel (m) along the body's up.
    pub wheel_travel_m: [f32; 4],
}

impl CarStance {
    pub fn new(xy: Vec2, yaw_rad: f32, size: CarSize, ground_z: GroundZ) -> CarStance {
        let k = size.scale();
        let heading = Quat::from_rotation_z(yaw_rad);
        let h = WHEEL_XY_M.map(|(dx, dy)| {
            let p = Vec3::new(xy.x, xy.y, 0.0) + heading * Vec3::new(dx * k.x, dy * k.y, 0.0);
            ground_z(p.x, p.y)
        });
        // the wheels form a rectangle centred on the car: the fitted
        // plane's height there is their mean, its slopes the mean
        // differences across (WHEEL_XY_M's order: front left, front right,
        // rear left, rear right), and each wheel's residual the twist, with
        // its sign
        let (half_x, half_y) = (WHEEL_XY_M[0].0 * k.x, WHEEL_XY_M[0].1 * k.y);
        let centre_z = (h[0] + h[1] + h[2] + h[3]) * 0.25;
        let slope_x = ((h[0] + h[1]) - (h[2] + h[3])) / (4.0 * half_x);
        let slope_y = ((h[0] + h[2]) - (h[1] + h[3])) / (4.0 * half_y);
        let twist = (h[0] - h[1] - h[2] + h[3]) * 0.25;
        let up_in_car = Vec3::new(-slope_x, -slope_y, 1.0).normalize();
        let tilt = Quat::from_rotation_arc(Vec3::Z, up_in_car);
        CarStance {
            world_from_car: Affine3A::from_rotation_translation(
                heading * tilt,
                Vec3::new(xy.x, xy.y, centre_z),
            ),
            // (vertical residuals; along the tilted up they differ by under 3 %)
            wheel_travel_m: [twist, -twist, -twist, twist],
        }
    }
}

/// A parked car ([`objects::car`]) at `xy` heading `yaw_rad`, standing on
/// the ground `ground_z` gives ([`CarStance`]).
pub fn car_on_ground(
    m: &mut Mesh,
    xy: Vec2,
    yaw_rad: f32,
    (paint, size): (MaterialId, CarSize),
    inst: u16,
    ground_z: GroundZ,
) {
    let stance = CarStance::new(xy, yaw_rad, size, ground_z);
    let mut car = Mesh::default();
    objects::car(&mut car, Vec3::ZERO, 0.0, paint, size, inst);
    // each tyre's vertices (once each: a quad's triangles share two) belong
    // to the wheel nearest them
    let k = size.scale();
    let contacts = WHEEL_XY_M.map(|(x, y)| Vec2::new(x * k.x, y * k.y));
    let mut tyre = vec![false; car.vertices_m.len()];
    for (t, s) in car.triangles.iter().zip(&car.surfaces) {
        if s.material == ids::TYRE {
            t.iter().for_each(|&v| tyre[v as usize] = true);
        }
    }
    for (p, _) in car.vertices_m.iter_mut().zip(tyre).filter(|(_, t)| *t) {
        p.z += stance.wheel_travel_m[nearest_wheel(p.truncate(), &contacts)];
    }
    m.append_transformed(&car, stance.world_from_car);
}

/// Which of the four wheel `contacts` (x-y, one frame with `p`) is nearest `p`.
fn nearest_wheel(p: Vec2, contacts: &[Vec2; 4]) -> usize {
    (0..4)
        .min_by(|&a, &b| {
            let d = |w: usize| p.distance_squared(contacts[w]);
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(0)
}

/// A bench ([`objects::bench`]) at `xy` facing `yaw_rad`, set level on the
/// ground `ground_z` gives: its seat 0.45 m above the highest ground under
/// its legs' corners, each leg reaching down to the lowest ground under its
/// own (as a bench set on a slope is installed: level, the downhill legs
/// longer).
pub fn bench_on_ground(m: &mut Mesh, xy: Vec2, yaw_rad: f32, inst: u16, ground_z: GroundZ) {
    let heading = Quat::from_rotation_z(yaw_rad);
    let (w, d) = (BENCH_LEG_HALF_WIDTH_M, BENCH_LEG_HALF_DEPTH_M);
    let feet = BENCH_LEG_X_M.map(|x| {
        [(x - w, -d), (x + w, -d), (x + w, d), (x - w, d)].map(|(dx, dy)| {
            let p = Vec3::new(xy.x, xy.y, 0.0) + heading * Vec3::new(dx, dy, 0.0);
            ground_z(p.x, p.y)
        })
    });
    let top = feet.iter().flatten().copied().fold(f32::MIN, f32::max);
    let lowest = feet.map(|leg| leg.into_iter().fold(f32::MAX, f32::min));
    objects::bench_with_legs(m, Vec3::new(xy.x, xy.y, top), yaw_rad, inst, lowest);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::terrain_height_m;
    use crate::scene_type::SceneType;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Per wheel, the lowest height (m) of its tyre's vertices above the
    /// ground: each tyre vertex belongs to the wheel whose contact point
    /// (`pose` of [`WHEEL_XY_M`]) is nearest.
    fn wheel_clearances_m(m: &Mesh, pose: Affine3A, size: CarSize, ground_z: GroundZ) -> [f32; 4] {
        let k = size.scale();
        let contacts = WHEEL_XY_M.map(|(x, y)| {
            pose.transform_point3(Vec3::new(x * k.x, y * k.y, 0.0))
                .truncate()
        });
        let mut low = [f32::MAX; 4];
        for (t, s) in m.triangles.iter().zip(&m.surfaces) {
            if s.material != ids::TYRE {
                continue;
            }
            for &v in t {
                let p = m.vertices_m[v as usize];
                let w = nearest_wheel(p.truncate(), &contacts);
                low[w] = low[w].min(p.z - ground_z(p.x, p.y));
            }
        }
        low
    }

    #[test]
    fn a_car_on_a_slope_stands_on_all_four_wheels_as_on_flat_ground() {
        let size = CarSize {
            length_m: 4.7,
            width_m: 1.8,
            height_m: 1.6,
        };
        let flat = |_: f32, _: f32| 0.0f32;
        let mut m = Mesh::default();
        let xy = Vec2::new(3.0, -2.0);
        car_on_ground(&mut m, xy, 0.0, (ids::CAR_PAINT, size), 1, &flat);
        let pose = CarStance::new(xy, 0.0, size, &flat).world_from_car;
        let on_flat = wheel_clearances_m(&m, pose, size, &flat);
        // the ten-sided tyres' lowest corners: the same for the four
        assert!(on_flat
            .iter()
            .all(|c| (c - on_flat[0]).abs() < 1e-5 && c.abs() < 0.02));
        // a plane of 12 % along x and 7 % along y, the car turned 40 degrees
        let slope = |x: f32, y: f32| 0.12 * x - 0.07 * y + 0.3;
        let yaw = 40f32.to_radians();
        let mut m = Mesh::default();
        car_on_ground(&mut m, xy, yaw, (ids::CAR_PAINT, size), 1, &slope);
        let pose = CarStance::new(xy, yaw, size, &slope).world_from_car;
        let on_slope = wheel_clearances_m(&m, pose, size, &slope);
        for (w, c) in on_slope.iter().enumerate() {
            // level at the centre's ground, a wheel would be 0.15 m off
            assert!(
                (c - on_flat[w]).abs() < 3e-3,
                "wheel {w}: {c} m, {on_flat:?} on flat ground"
            );
        }
        // the body's axes tilt with the plane: its up is the plane's normal
        let up = pose.transform_vector3(Vec3::Z);
        let normal = Vec3::new(-0.12, 0.07, 1.0).normalize();
        assert!(up.angle_between(normal) < 1e-4, "{up} against {normal}");
    }

    #[test]
    fn cars_on_the_real_relief_keep_every_wheel_on_the_ground() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let size = CarSize::MODEL;
        let flat = |_: f32, _: f32| 0.0f32;
        let mut m = Mesh::default();
        car_on_ground(&mut m, Vec2::ZERO, 0.0, (ids::CAR_PAINT, size), 1, &flat);
        let flat_clearance = wheel_clearances_m(
            &m,
            CarStance::new(Vec2::ZERO, 0.0, size, &flat).world_from_car,
            size,
            &flat,
        )[0];
        let mut worst = 0.0f32;
        for t in [SceneType::Rural, SceneType::Forest, SceneType::GreenSpace] {
            for _ in 0..40 {
                let phases = [0; 3].map(|_| rng.random_range(0.0..std::f32::consts::TAU));
                let ground = move |x: f32, y: f32| terrain_height_m(t, phases, x, y);
                let xy = Vec2::new(rng.random_range(-40.0..40.0), rng.random_range(-40.0..40.0));
                let yaw = rng.random_range(0.0..std::f32::consts::TAU);
                let mut m = Mesh::default();
                car_on_ground(&mut m, xy, yaw, (ids::CAR_PAINT, size), 1, &ground);
                let pose = CarStance::new(xy, yaw, size, &ground).world_from_car;
                for c in wheel_clearances_m(&m, pose, size, &ground) {
                    worst = worst.max((c - flat_clearance).abs());
                }
            }
        }
        // the ground under a tyre slopes against the body by up to 0.07
        // (the twist's gradient and the curvature): a tyre's edge up to 2.5
        // cm in or above it (without the wheels' travel 7.6 cm, set level
        // at the centre's ground 19 cm)
        assert!(worst < 0.03, "a wheel {worst} m off the ground");
    }

    #[test]
    fn a_bench_on_a_slope_is_level_and_no_leg_is_short_of_the_ground() {
        // 20 % along the bench and 5 % across it
        let slope = |x: f32, y: f32| 0.2 * x + 0.05 * y;
        let mut m = Mesh::default();
        bench_on_ground(&mut m, Vec2::new(1.0, 1.0), 0.0, 1, &slope);
        let seat: Vec<Vec3> = m.vertices_m[..24].to_vec();
        let seat_top = seat.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        // level: its top corners at one height, 0.48 m (seat 0.45 + 0.03)
        // above the highest leg corner, at (1.83, 1.2)
        assert!(seat
            .iter()
            .all(|p| p.z == seat_top || p.z < seat_top - 0.05));
        assert!(
            (seat_top - (slope(1.83, 1.2) + 0.48)).abs() < 1e-5,
            "{seat_top}"
        );
        for (t, s) in m.triangles.iter().zip(&m.surfaces) {
            if s.material != ids::METAL_POLE {
                continue;
            }
            for &v in t {
                let p = m.vertices_m[v as usize];
                let below = slope(p.x, p.y) - p.z;
                // a leg's foot reaches the ground, 5 mm into it at its
                // lowest corner (its highest 0.012 + 0.02 m deeper across
                // the 0.06 x 0.4 m foot), nothing floats
                if p.z < seat_top - 0.2 && p.z < slope(p.x, p.y) + 0.3 {
                    assert!(
                        (0.0049..0.0372).contains(&below),
                        "{p}: {below} m below the ground"
                    );
                }
            }
        }
    }

    #[test]
    fn a_bench_on_level_ground_is_the_level_bench() {
        let (mut a, mut b) = (Mesh::default(), Mesh::default());
        objects::bench(&mut a, Vec3::new(2.0, -1.0, 0.25), 0.3, 4);
        bench_on_ground(&mut b, Vec2::new(2.0, -1.0), 0.3, 4, &|_, _| 0.25);
        assert_eq!(a.vertices_m, b.vertices_m);
        assert_eq!(a.surfaces, b.surfaces);
        // the legs of the bench before legs reached down to the ground: 5
        // mm in it, up to 0.445 m, the seat's underside
        let legs: Vec<f32> = a
            .triangles
            .iter()
            .zip(&a.surfaces)
            .filter(|(_, s)| s.material == ids::METAL_POLE)
            .flat_map(|(t, _)| t.map(|v| a.vertices_m[v as usize].z))
            .collect();
        let low = legs.iter().copied().fold(f32::MAX, f32::min);
        assert!((low - 0.245).abs() < 1e-6, "{low}");
        assert!(legs.iter().any(|z| (z - 0.695).abs() < 1e-6), "{legs:?}");
    }
}
