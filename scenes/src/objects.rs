//! Builders for the objects the layouts place: one function per kind, each
//! shaped so it reads as its class at 0.4 m voxels and in the cameras.

use crate::class::Class;
use crate::lighting::PointLight;
use crate::material::{ids, MaterialId};
use crate::mesh::{Mesh, Surface};
use glam::{Quat, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

fn s(class: Class, material: MaterialId, instance: u16) -> Surface {
    Surface {
        class,
        material,
        instance,
    }
}

/// Rotates a local offset by yaw and adds it to a base point.
fn at(base: Vec3, yaw_rad: f32, local: Vec3) -> Vec3 {
    base + Quat::from_rotation_z(yaw_rad) * local
}

/// A car's outer size (m): length, width, height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarSize {
    pub length_m: f32,
    pub width_m: f32,
    pub height_m: f32,
}

impl CarSize {
    /// The figure the car meshes are drawn at (a compact saloon).
    pub const MODEL: CarSize = CarSize {
        length_m: 4.3,
        width_m: 1.8,
        height_m: 1.5,
    };

    /// A size drawn from the range of European passenger cars, small car to
    /// estate and compact SUV: 3.8-5.0 m long, 1.70-1.85 m wide (the body;
    /// the urban street's lanes and parking rows, 1.95 m apart, leave room
    /// for two at 1.85 with their tyres), 1.4-1.7 m high.
    pub fn draw(rng: &mut ChaCha8Rng) -> CarSize {
        CarSize {
            length_m: rng.random_range(3.8..5.0),
            width_m: rng.random_range(1.70..1.85),
            height_m: rng.random_range(1.4..1.7),
        }
    }

    /// The scale from [`CarSize::MODEL`] along each axis.
    pub(crate) fn scale(&self) -> Vec3 {
        Vec3::new(
            self.length_m / CarSize::MODEL.length_m,
            self.width_m / CarSize::MODEL.width_m,
            self.height_m / CarSize::MODEL.height_m,
        )
    }
}

/// A parked car: body, cabin with glass, four wheels, and unlit tail lamps
/// (their reflex reflectors still return the LiDAR's beam). `base` is the
/// ground point under its centre.
pub fn car(m: &mut Mesh, base: Vec3, yaw_rad: f32, paint: MaterialId, size: CarSize, inst: u16) {
    car_body(m, base, yaw_rad, (paint, ids::TYRE), size, inst);
    tail_lamps(m, base, yaw_rad, ids::TAILLIGHT_UNLIT, size, inst);
}

/// The car's two tail lamps, of `material`.
fn tail_lamps(
    m: &mut Mesh,
    base: Vec3,
    yaw_rad: f32,
    material: MaterialId,
    size: CarSize,
    inst: u16,
) {
    let k = size.scale();
    for dy in [0.62f32, -0.62] {
        m.add_box(
            at(base, yaw_rad, Vec3::new(-2.16, dy, 0.8) * k),
            Vec3::new(0.04, 0.3, 0.12) * k,
            yaw_rad,
            s(Class::Car, material, inst),
        );
    }
}

/// Where the four wheels touch the ground at [`CarSize::MODEL`] (m, the
/// car's frame: x forward, y left), scaled with the car's length and width.
pub(crate) const WHEEL_XY_M: [(f32, f32); 4] =
    [(1.35, 0.82), (1.35, -0.82), (-1.35, 0.82), (-1.35, -0.82)];

/// A car without lamps: body, cabin with glass, four wheels of material
/// `tyre`, drawn at [`CarSize::MODEL`] and scaled to `size` along each axis.
fn car_body(
    m: &mut Mesh,
    base: Vec3,
    yaw_rad: f32,
    (paint, tyre): (MaterialId, MaterialId),
    size: CarSize,
    inst: u16,
) {
    let k = size.scale();
    m.add_box(
        at(base, yaw_rad, Vec3::new(0.0, 0.0, 0.65) * k),
        Vec3::new(4.3, 1.8, 0.7) * k,
        yaw_rad,
        s(Class::Car, paint, inst),
    );
    m.add_box(
        at(base, yaw_rad, Vec3::new(-0.2, 0.0, 1.25) * k),
        Vec3::new(2.3, 1.6, 0.5) * k,
        yaw_rad,
        s(Class::Car, ids::GLASS, inst),
    );
    // the wheels' radius with the height, so they touch the ground
    for (dx, dy) in WHEEL_XY_M {
        let c = at(base, yaw_rad, Vec3::new(dx, dy, 0.33) * k);
        let axis = Quat::from_rotation_z(yaw_rad) * Vec3::Y * (0.11 * k.y);
        m.add_cylinder(
            c - axis,
            c + axis,
            0.33 * k.z,
            10,
            s(Class::Car, tyre, inst),
        );
    }
}

/// A car with its engine running and its lights on: the body warm, head and tail lights
/// that glow at night.
pub fn running_car(m: &mut Mesh, base: Vec3, yaw_rad: f32, size: CarSize, inst: u16) {
    let running = (ids::CAR_PAINT_RUNNING, ids::TYRE_RUNNING);
    car_body(m, base, yaw_rad, running, size, inst);
    let k = size.scale();
    // the engine bay's bonnet, 1 cm proud of the body's top in front of the
    // cabin, and its grille between the headlights
    m.add_box(
        at(base, yaw_rad, Vec3::new(1.55, 0.0, 1.005) * k),
        Vec3::new(1.2, 1.7, 0.01) * k,
        yaw_rad,
        s(Class::Car, ids::HOOD_RUNNING, inst),
    );
    m.add_box(
        at(base, yaw_rad, Vec3::new(2.16, 0.0, 0.68) * k),
        Vec3::new(0.04, 0.9, 0.26) * k,
        yaw_rad,
        s(Class::Car, ids::HOOD_RUNNING, inst),
    );
    // the tailpipe under the rear bumper, along the car
    let pipe = at(base, yaw_rad, Vec3::new(-2.2, 0.5, 0.25) * k);
    let along = Quat::from_rotation_z(yaw_rad) * Vec3::X * (0.08 * k.x);
    m.add_cylinder(
        pipe - along,
        pipe + along,
        0.035 * k.z,
        8,
        s(Class::Car, ids::EXHAUST_RUNNING, inst),
    );
    for dy in [0.62f32, -0.62] {
        m.add_box(
            at(base, yaw_rad, Vec3::new(2.16, dy, 0.75) * k),
            Vec3::new(0.04, 0.3, 0.14) * k,
            yaw_rad,
            s(Class::Car, ids::HEADLIGHT, inst),
        );
    }
    tail_lamps(m, base, yaw_rad, ids::TAILLIGHT, size, inst);
}

/// A motorcycle: two wheels, a body and a seat.
pub fn motorcycle(m: &mut Mesh, base: Vec3, yaw_rad: f32, inst: u16) {
    for dx in [0.72, -0.72] {
        let c = at(base, yaw_rad, Vec3::new(dx, 0.0, 0.31));
        let axis = Quat::from_rotation_z(yaw_rad) * Vec3::Y * 0.06;
        m.add_cylinder(
            c - axis,
            c + axis,
            0.31,
            10,
            s(Class::Motorcycle, ids::TYRE, inst),
        );
    }
    m.add_box(
        at(base, yaw_rad, Vec3::new(0.0, 0.0, 0.62)),
        Vec3::new(1.2, 0.32, 0.42),
        yaw_rad,
        s(Class::Motorcycle, ids::CAR_PAINT, inst),
    );
    m.add_box(
        at(base, yaw_rad, Vec3::new(0.65, 0.0, 1.0)),
        Vec3::new(0.08, 0.7, 0.06),
        yaw_rad,
        s(Class::Motorcycle, ids::BARE_METAL, inst),
    );
}

/// A bicycle: thin wheels and a thin frame.
pub fn bicycle(m: &mut Mesh, base: Vec3, yaw_rad: f32, inst: u16) {
    let sf = s(Class::Bicycle, ids::METAL_POLE, inst);
    for dx in [0.52, -0.52] {
        let c = at(base, yaw_rad, Vec3::new(dx, 0.0, 0.34));
        let axis = Quat::from_rotation_z(yaw_rad) * Vec3::Y * 0.02;
        m.add_cylinder(
            c - axis,
            c + axis,
            0.34,
            12,
            s(Class::Bicycle, ids::TYRE, inst),
        );
    }
    let p = |x: f32, z: f32| at(base, yaw_rad, Vec3::new(x, 0.0, z));
    m.add_cylinder(p(-0.52, 0.34), p(0.0, 0.75), 0.02, 4, sf);
    m.add_cylinder(p(0.0, 0.75), p(0.52, 0.34), 0.02, 4, sf);
    m.add_cylinder(p(-0.1, 0.9), p(0.45, 0.85), 0.02, 4, sf);
    m.add_cylinder(p(-0.52, 0.34), p(0.05, 0.34), 0.02, 4, sf);
}

/// The height (m) the pedestrian figure is drawn at, head top above the soles.
pub const PEDESTRIAN_HEIGHT_M: f32 = 1.74;

/// Adults' heights drawn for the scenes' people (m), uniformly: both sexes'
/// usual range (NCD Risk Factor Collaboration, eLife 2016: national mean
/// heights of about 1.50-1.83 m; within a population the standard
/// deviation is about 7 cm).
pub const PEDESTRIAN_HEIGHTS_M: std::ops::Range<f32> = 1.55..1.92;

/// A walking pedestrian `height_m` tall in a mid-stride pose; `phase` in
/// 0..1 sets the stride. Drawn at [`PEDESTRIAN_HEIGHT_M`] and scaled, all
/// its proportions with it.
pub fn pedestrian(m: &mut Mesh, base: Vec3, yaw_rad: f32, phase: f32, height_m: f32, inst: u16) {
    let k = height_m / PEDESTRIAN_HEIGHT_M;
    let sf = s(Class::Pedestrian, ids::SKIN_CLOTH, inst);
    let swing = (phase * std::f32::consts::TAU).sin() * 0.35;
    let local = |x: f32, y: f32, z: f32| at(base, yaw_rad, Vec3::new(x, y, z) * k);
    for (side, sign) in [(0.1f32, 1.0f32), (-0.1, -1.0)] {
        let hip = local(0.0, side, 0.9);
        // the leg's end cap 2 cm up: tilted by the swing (14 deg at most)
        // its lowest rim stays within 0-2 cm of the ground (at 5 cm the
        // feet hovered 3-5 cm over it)
        let foot = local(sign * swing * 0.6, side, 0.02);
        m.add_cylinder(foot, hip, 0.075 * k, 6, sf);
        let shoulder = local(0.0, side * 2.2, 1.42);
        let hand = local(-sign * swing * 0.5, side * 2.4, 0.85);
        m.add_cylinder(hand, shoulder, 0.045 * k, 5, sf);
    }
    m.add_box(
        local(0.0, 0.0, 1.18),
        Vec3::new(0.24, 0.4, 0.56) * k,
        yaw_rad,
        sf,
    );
    m.add_ellipsoid(local(0.0, 0.0, 1.62), Vec3::new(0.1, 0.09, 0.12) * k, sf);
}

/// A tree's size (m): its height, its trunk's radius and its canopy's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeShape {
    pub height: f32,
    pub trunk_r: f32,
    pub canopy_r: f32,
}

impl TreeShape {
    /// A tree 4.5-9 m tall, its trunk 0.12-0.3 m and its canopy 1.5-3 m in radius.
    pub fn draw(rng: &mut ChaCha8Rng) -> TreeShape {
        TreeShape {
            height: rng.random_range(4.5..9.0f32),
            trunk_r: rng.random_range(0.12..0.3f32),
            canopy_r: rng.random_range(1.5..3.0f32),
        }
    }
}

/// A tree: trunk and canopy.
pub fn tree(m: &mut Mesh, base: Vec3, shape: TreeShape, inst: u16) {
    let TreeShape {
        height,
        trunk_r,
        canopy_r,
    } = shape;
    let trunk_top = base + Vec3::Z * (height - canopy_r * 0.8);
    m.add_cylinder(
        base - Vec3::Z * 0.2,
        trunk_top + Vec3::Z * 0.5,
        trunk_r,
        8,
        s(Class::Vegetation, ids::BARK, inst),
    );
    m.add_ellipsoid(
        trunk_top + Vec3::Z * canopy_r * 0.6,
        Vec3::new(canopy_r, canopy_r, canopy_r * 0.85),
        s(Class::Vegetation, ids::FOLIAGE, inst),
    );
}

/// A bush (undergrowth).
pub fn bush(m: &mut Mesh, base: Vec3, radius_m: f32, inst: u16) {
    m.add_ellipsoid(
        base + Vec3::Z * radius_m * 0.6,
        Vec3::new(radius_m, radius_m, radius_m * 0.8),
        s(Class::Vegetation, ids::FOLIAGE, inst),
    );
}

/// A hedge along the local x axis.
pub fn hedge(m: &mut Mesh, base: Vec3, length_m: f32, yaw_rad: f32, inst: u16) {
    m.add_box(
        base + Vec3::Z * 0.6,
        Vec3::new(length_m, 0.8, 1.2),
        yaw_rad,
        s(Class::Vegetation, ids::FOLIAGE, inst),
    );
}

/// A building: walls, a flat or gable roof, windows in a grid (some lit at night).
#[allow(clippy::too_many_arguments)]
pub fn building(
    m: &mut Mesh,
    base: Vec3,
    size_m: Vec3,
    yaw_rad: f32,
    wall: MaterialId,
    gable: bool,
    night: bool,
    rng: &mut ChaCha8Rng,
    inst: u16,
) {
    let wall_s = s(Class::Building, wall, inst);
    m.add_box(
        base + Vec3::Z * (size_m.z * 0.5 - 0.3),
        Vec3::new(size_m.x, size_m.y, size_m.z + 0.6),
        yaw_rad,
        wall_s,
    );
    if gable {
        m.add_gable_roof(
            base + Vec3::Z * size_m.z,
            Vec3::new(size_m.x + 0.6, size_m.y + 0.6, 2.5),
            yaw_rad,
            s(Class::Building, ids::ROOF_TILE, inst),
        );
    }
    // windows on the two long facades, 3 m storeys
    let storeys = ((size_m.z - 0.8) / 3.0).floor().max(1.0) as i32;
    let cols = ((size_m.x - 1.0) / 2.5).floor().max(1.0) as i32;
    for side in [-1.0f32, 1.0] {
        for st in 0..storeys {
            for c in 0..cols {
                let x = -size_m.x * 0.5 + (c as f32 + 0.5) * size_m.x / cols as f32;
                let z = 1.6 + st as f32 * 3.0;
                let lit = night && rng.random_bool(0.35);
                let mat = if lit { ids::LIT_WINDOW } else { ids::GLASS };
                let c_m = at(
                    base,
                    yaw_rad,
                    Vec3::new(x, side * (size_m.y * 0.5 + 0.02), z),
                );
                m.add_box(
                    c_m,
                    Vec3::new(1.2, 0.08, 1.4),
                    yaw_rad,
                    s(Class::Building, mat, inst),
                );
            }
        }
    }
}

/// Depth (m) a fence post stands in the ground.
const POST_FOOTING_M: f32 = 0.1;

/// A fence along its local x, centred on `base` (only its x, y are used):
/// posts every 2 m or less, each standing on the ground `ground_z(x, y)` at
/// its own place ([`POST_FOOTING_M`] deep), and two rails from post to post,
/// pitched with the ground between them (a level fence sank up to 0.55 m
/// into the rural relief at one end).
pub fn fence(
    m: &mut Mesh,
    base: Vec3,
    length_m: f32,
    yaw_rad: f32,
    material: MaterialId,
    inst: u16,
    ground_z: &dyn Fn(f32, f32) -> f32,
) {
    let sf = s(Class::Barrier, material, inst);
    let n = (length_m / 2.0).ceil().max(1.0) as i32;
    let post_x = |i: i32| -length_m * 0.5 + i as f32 * length_m / n as f32;
    let on_ground = |x: f32| {
        let p = at(base, yaw_rad, Vec3::new(x, 0.0, 0.0));
        Vec3::new(p.x, p.y, ground_z(p.x, p.y))
    };
    let posts: Vec<Vec3> = (0..=n).map(|i| on_ground(post_x(i))).collect();
    let post_h = 1.1 + POST_FOOTING_M;
    for p in &posts {
        m.add_box(
            *p + Vec3::Z * (post_h * 0.5 - POST_FOOTING_M),
            Vec3::new(0.1, 0.1, post_h),
            yaw_rad,
            sf,
        );
    }
    for pair in posts.windows(2) {
        // from post to post, pitched with the ground between them
        let d = pair[1] - pair[0];
        let pitch = d.z.atan2(d.truncate().length());
        let rot = Quat::from_rotation_z(yaw_rad) * Quat::from_rotation_y(-pitch);
        let mid = (pair[0] + pair[1]) * 0.5;
        // its ends 3 cm short of the posts' centres, inside the posts: the
        // next rail's end face is not on the same plane
        let length = d.length() - 0.06;
        for z in [0.45, 0.95] {
            m.add_oriented_box(mid + Vec3::Z * z, Vec3::new(length, 0.05, 0.08), rot, sf);
        }
    }
}

/// A bollard (barrier).
pub fn bollard(m: &mut Mesh, base: Vec3, inst: u16) {
    m.add_cylinder(
        base - Vec3::Z * 0.1,
        base + Vec3::Z * 0.9,
        0.1,
        8,
        s(Class::Barrier, ids::METAL_POLE, inst),
    );
}

/// A bench: seat, back and legs, on level ground at `base`.
pub fn bench(m: &mut Mesh, base: Vec3, yaw_rad: f32, inst: u16) {
    bench_with_legs(m, base, yaw_rad, inst, [base.z; 2]);
}

/// How far (m) a bench's leg reaches under the ground below it.
pub(crate) const BENCH_LEG_FOOTING_M: f32 = 0.005;
/// A bench's legs: at x = -0.8 and +0.8 m of its frame, 0.06 m wide (x)
/// and 0.4 m deep (y).
pub(crate) const BENCH_LEG_X_M: [f32; 2] = [-0.8, 0.8];
pub(crate) const BENCH_LEG_HALF_DEPTH_M: f32 = 0.2;
pub(crate) const BENCH_LEG_HALF_WIDTH_M: f32 = 0.03;

/// A bench whose seat is 0.45 m above `base` and whose leg at
/// [`BENCH_LEG_X_M`]`[k]` reaches down from the seat to
/// [`BENCH_LEG_FOOTING_M`] under the height `ground_z[k]`.
pub(crate) fn bench_with_legs(
    m: &mut Mesh,
    base: Vec3,
    yaw_rad: f32,
    inst: u16,
    ground_z: [f32; 2],
) {
    let sf = s(Class::Manmade, ids::WOOD, inst);
    m.add_box(
        at(base, yaw_rad, Vec3::new(0.0, 0.0, 0.45)),
        Vec3::new(1.8, 0.45, 0.06),
        yaw_rad,
        sf,
    );
    m.add_box(
        at(base, yaw_rad, Vec3::new(0.0, 0.22, 0.75)),
        Vec3::new(1.8, 0.05, 0.4),
        yaw_rad,
        sf,
    );
    // the legs 5 cm shallower than the seat: with its depth their sides
    // would lie in the seat's side planes, two materials on one plane; an
    // upright on each carries the back (from inside the seat to 5 cm below
    // the back's top, thinner than the back: no shared planes either)
    for (dx, ground) in BENCH_LEG_X_M.into_iter().zip(ground_z) {
        let (top, bottom) = (0.445, ground - base.z - BENCH_LEG_FOOTING_M);
        m.add_box(
            at(base, yaw_rad, Vec3::new(dx, 0.0, (top + bottom) * 0.5)),
            Vec3::new(
                2.0 * BENCH_LEG_HALF_WIDTH_M,
                2.0 * BENCH_LEG_HALF_DEPTH_M,
                top - bottom,
            ),
            yaw_rad,
            s(Class::Manmade, ids::METAL_POLE, inst),
        );
        m.add_box(
            at(base, yaw_rad, Vec3::new(dx, 0.22, 0.675)),
            Vec3::new(0.05, 0.04, 0.45),
            yaw_rad,
            s(Class::Manmade, ids::METAL_POLE, inst),
        );
    }
}

/// A waste bin.
pub fn bin(m: &mut Mesh, base: Vec3, inst: u16) {
    m.add_cylinder(
        base,
        base + Vec3::Z * 1.0,
        0.3,
        10,
        s(Class::Manmade, ids::PLASTIC, inst),
    );
}

/// A sign: a thin post (pillar) and a plate (manmade).
pub fn sign(m: &mut Mesh, base: Vec3, yaw_rad: f32, inst: u16) {
    m.add_cylinder(
        base - Vec3::Z * 0.1,
        base + Vec3::Z * 2.4,
        0.04,
        6,
        s(Class::Pillar, ids::METAL_POLE, inst),
    );
    // an aluminium plate, its face towards local -x covered with
    // retro-reflective sheeting 2 mm in front of it (its back stays bare)
    let centre = base + Vec3::Z * 2.2;
    m.add_box(
        centre,
        Vec3::new(0.05, 0.6, 0.6),
        yaw_rad,
        s(Class::Manmade, ids::METAL_POLE, inst),
    );
    let face = |y: f32, z: f32| at(centre, yaw_rad, Vec3::new(-0.027, y, z));
    m.add_quad(
        face(0.3, -0.3),
        face(-0.3, -0.3),
        face(-0.3, 0.3),
        face(0.3, 0.3),
        s(Class::Manmade, ids::SIGN_SHEETING, inst),
    );
}

/// A street lamp: pole (pillar) and head (manmade); returns its light.
pub fn street_lamp(m: &mut Mesh, base: Vec3, inst: u16) -> PointLight {
    let top = base + Vec3::Z * 5.5;
    m.add_cylinder(
        base - Vec3::Z * 0.1,
        top,
        0.09,
        8,
        s(Class::Pillar, ids::METAL_POLE, inst),
    );
    m.add_box(
        top + Vec3::Z * 0.1,
        Vec3::new(0.6, 0.3, 0.2),
        0.0,
        s(Class::Manmade, ids::LAMP_HEAD, inst),
    );
    // under the head, clear of the pole, so that the pole and the head cast
    // their shadows as a real lamp's do
    PointLight::omni(top + Vec3::new(0.2, 0.0, -0.03), Vec3::new(3.0, 2.6, 1.9))
}

/// The lights of a running car (`running_car` at the origin, yaw 0, facing
/// +x): two low-beam headlights aimed 3 degrees down, dimmed above their
/// cut-off just below the horizontal, and two red tail lights, each just
/// outside its lamp's box.
pub fn running_car_lights(size: CarSize) -> Vec<PointLight> {
    let (mut out, k) = (Vec::new(), size.scale());
    let down = 3f32.to_radians();
    for dy in [0.62f32, -0.62] {
        out.push(PointLight {
            position_m: Vec3::new(2.25, dy, 0.75) * k,
            intensity_rgb: Vec3::new(9.0, 8.6, 7.4),
            spot: Some(crate::lighting::Spot {
                axis: Vec3::new(down.cos(), 0.0, -down.sin()),
                cos_full: 20f32.to_radians().cos(),
                cos_cutoff: 40f32.to_radians().cos(),
                // the cut-off of UN ECE R112, aimed 0.57 degrees down:
                // its steepest gradient there, full half a degree below, a
                // 32nd half a degree above
                horizon: Some(crate::lighting::BeamCutoff::new(
                    Vec3::Z,
                    (-1.07f32).to_radians(),
                    (-0.07f32).to_radians(),
                    1.0 / 32.0,
                )),
            }),
        });
        out.push(PointLight {
            position_m: Vec3::new(-2.25, dy, 0.8) * k,
            // a tail light is about a thousandth of a low beam
            intensity_rgb: Vec3::new(0.012, 0.0012, 0.0006),
            spot: Some(crate::lighting::Spot {
                axis: Vec3::NEG_X,
                cos_full: 45f32.to_radians().cos(),
                cos_cutoff: 85f32.to_radians().cos(),
                horizon: None,
            }),
        });
    }
    out
}

/// A column or pole (pillar) of `material`: a metal post, a concrete
/// column, a wooden utility pole.
pub fn pole(
    m: &mut Mesh,
    base: Vec3,
    height_m: f32,
    radius_m: f32,
    material: crate::material::MaterialId,
    inst: u16,
) {
    m.add_cylinder(
        base - Vec3::Z * 0.1,
        base + Vec3::Z * height_m,
        radius_m,
        8,
        s(Class::Pillar, material, inst),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lowest and highest vertex heights of a mesh (m).
    fn z_span(m: &Mesh) -> (f32, f32) {
        m.vertices_m
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), p| {
                (lo.min(p.z), hi.max(p.z))
            })
    }

    #[test]
    fn a_fence_on_a_slope_stands_in_the_ground_post_by_post() {
        // a 10 % slope along x: each post's foot 0.1 m below the ground at
        // its own place, its top 1.1 m above
        let ground = |x: f32, _y: f32| 0.1 * x + 2.0;
        let mut m = Mesh::default();
        fence(
            &mut m,
            Vec3::new(4.0, 1.0, 0.0),
            9.9,
            0.0,
            ids::WOOD,
            3,
            &ground,
        );
        let boxes: Vec<(f32, f32, f32)> = m
            .vertices_m
            .chunks(24)
            .map(|b| {
                let (lo, hi) = z_span(&Mesh {
                    vertices_m: b.to_vec(),
                    ..Mesh::default()
                });
                let x = b.iter().map(|p| p.x).sum::<f32>() / b.len() as f32;
                (x, lo, hi)
            })
            .collect();
        // 6 posts (9.9 m in 5 gaps) and two rails per gap
        assert_eq!(boxes.len(), 6 + 10);
        for &(x, lo, hi) in &boxes[..6] {
            approx::assert_abs_diff_eq!(lo, ground(x, 0.0) - 0.1, epsilon = 1e-4);
            approx::assert_abs_diff_eq!(hi, ground(x, 0.0) + 1.1, epsilon = 1e-4);
        }
        // each rail's centre 0.45 or 0.95 m above the ground midway between
        // its posts, and it climbs with the slope (0.198 m over its 1.98 m)
        for rail in m.vertices_m[6 * 24..].chunks(24) {
            let c = rail.iter().sum::<Vec3>() / 24.0;
            let above = c.z - ground(c.x, 0.0);
            assert!(
                (above - 0.45).abs() < 1e-4 || (above - 0.95).abs() < 1e-4,
                "{c}"
            );
            // the slope of z on x over its corners (the box is symmetric)
            let cov: f32 = rail.iter().map(|p| (p.x - c.x) * (p.z - c.z)).sum();
            let var: f32 = rail.iter().map(|p| (p.x - c.x).powi(2)).sum();
            approx::assert_abs_diff_eq!(cov / var, 0.1, epsilon = 0.005);
        }
        // on flat ground: from the footing to the posts' tops
        let mut flat = Mesh::default();
        fence(&mut flat, Vec3::ZERO, 8.0, 0.0, ids::WOOD, 3, &|_, _| 0.0);
        let (lo, hi) = z_span(&flat);
        approx::assert_abs_diff_eq!(lo, -0.1, epsilon = 1e-6);
        approx::assert_abs_diff_eq!(hi, 1.1, epsilon = 1e-6);
    }

    #[test]
    fn a_pedestrian_stands_on_the_ground_in_every_phase() {
        for k in 0..40 {
            let mut m = Mesh::default();
            let base = Vec3::new(3.0, -2.0, 0.12);
            pedestrian(
                &mut m,
                base,
                k as f32 * 0.3,
                k as f32 / 40.0,
                PEDESTRIAN_HEIGHT_M,
                1,
            );
            let (lo, hi) = z_span(&m);
            // the lower foot touches (within 2 cm, at most 5 mm into it)
            assert!(
                lo - base.z > -0.005 && lo - base.z < 0.0201,
                "phase {}: lowest {lo}",
                k as f32 / 40.0
            );
            assert!((1.7..1.8).contains(&(hi - base.z)), "height {hi}");
        }
        // sized: the head's top at the height, the feet still on the ground
        for (k, height) in [1.55f32, 1.74, 1.91].into_iter().enumerate() {
            let mut m = Mesh::default();
            let base = Vec3::new(-1.0, 4.0, 0.3);
            pedestrian(&mut m, base, 0.4, k as f32 * 0.3, height, 1);
            let (lo, hi) = z_span(&m);
            assert!((hi - base.z - height).abs() < 1e-4, "{height}: top {hi}");
            assert!(
                lo - base.z > -0.006 && lo - base.z < 0.023,
                "{height}: lowest {lo}"
            );
        }
    }

    #[test]
    fn a_car_has_the_size_drawn_and_stands_on_its_wheels() {
        let mut rng = crate::rng::stream(3, &[1]);
        for _ in 0..8 {
            let size = CarSize::draw(&mut rng);
            let mut m = Mesh::default();
            let base = Vec3::new(2.0, -1.0, 0.2);
            car(&mut m, base, 0.0, ids::CAR_PAINT, size, 1);
            let (lo, hi) = m
                .vertices_m
                .iter()
                .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                });
            let extent = hi - lo;
            // the body's length and width, with the model's tail lamps 3 cm
            // beyond its back and tyres 3 cm beyond its sides scaled alike;
            // the cabin's top; the tyres touch the ground
            let k = size.scale();
            assert!((extent.x - 4.33 * k.x).abs() < 1e-3, "{size:?}: {extent}");
            assert!((extent.y - 1.86 * k.y).abs() < 1e-3, "{size:?}: {extent}");
            assert!(
                (hi.z - base.z - size.height_m).abs() < 1e-3,
                "{size:?}: {hi}"
            );
            // (the decagonal tyres' lowest corners 1.6-1.9 cm up)
            assert!(
                lo.z - base.z > 0.0 && lo.z - base.z < 0.02,
                "{size:?}: lowest {lo}"
            );
            assert!((3.8..5.0).contains(&size.length_m) && (1.4..1.7).contains(&size.height_m));
        }
    }

    #[test]
    fn the_scenes_people_differ_in_height() {
        // standing and walking, over the scene types: the drawn range
        use crate::{Lighting, Scene, SceneType};
        let mut heights = Vec::new();
        for t in SceneType::ALL {
            let scene = Scene::generate(t, Lighting::Day, 7).unwrap();
            heights.extend(
                scene
                    .actors
                    .iter()
                    .filter(|a| a.kind == "pedestrian")
                    .map(|a| a.height_m()),
            );
        }
        let (lo, hi) = heights
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), &h| (lo.min(h), hi.max(h)));
        assert!(heights.len() >= 6, "{heights:?}");
        assert!(
            lo >= 1.55 - 1e-3 && hi <= 1.92 + 1e-3 && hi - lo > 0.15,
            "{heights:?}"
        );
    }

    #[test]
    fn a_bench_back_rests_on_its_uprights() {
        let mut m = Mesh::default();
        bench(&mut m, Vec3::ZERO, 0.0, 1);
        // seat, back, two legs and two uprights: six boxes of 12 triangles
        assert_eq!(m.triangles.len(), 72);
        // every height from the ground to the back's top is inside some box
        // at the legs' x: nothing floats
        let x = 0.8;
        let covered = |z: f32| {
            m.triangles.chunks(12).any(|faces| {
                let corners: Vec<Vec3> = faces
                    .iter()
                    .flat_map(|t| t.map(|v| m.vertices_m[v as usize]))
                    .collect();
                let (lo, hi) = corners.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| {
                    (lo.min(*p), hi.max(*p))
                });
                (lo.x..=hi.x).contains(&x) && (lo.z..=hi.z).contains(&z)
            })
        };
        for k in 0..95 {
            let z = k as f32 * 0.01;
            assert!(covered(z), "nothing at x {x}, z {z}");
        }
    }
}
