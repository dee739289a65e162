//! Lamp light at night: street lamps and vehicle lights light the surfaces
//! they reach by the inverse-square law, the pole, static objects and moving
//! actors cast shadows, headlights light the road ahead only; and the
//! anchored shadow sampling agrees with testing every pixel.

use glam::{Affine3A, Vec2, Vec3};
use kennel_render::gbuffer::{GBuffer, GSample};
use kennel_render::pal::PalRenderer;
use kennel_render::shadows::{CameraLight, ShadowSampling};
use kennel_scenes::actors;
use kennel_scenes::class::Class;
use kennel_scenes::lighting::{PointLight, SceneLighting};
use kennel_scenes::material::ids;
use kennel_scenes::mesh::{Mesh, Surface};
use kennel_scenes::objects;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

const FACE: u32 = 512;

fn ground() -> Surface {
    Surface {
        class: Class::DriveableSurface,
        material: ids::ASPHALT,
        instance: 0,
    }
}

/// A flat 80 m square of asphalt at z = 0 with a street lamp at the origin
/// and a 3 m tall box at x = 4; its lamp is the scene's only light.
fn lamp_scene() -> Scene {
    let mut m = Mesh::default();
    let h = 40.0;
    m.add_quad(
        Vec3::new(-h, -h, 0.0),
        Vec3::new(h, -h, 0.0),
        Vec3::new(h, h, 0.0),
        Vec3::new(-h, h, 0.0),
        ground(),
    );
    let lamp = objects::street_lamp(&mut m, Vec3::ZERO, 1);
    m.add_box(
        Vec3::new(4.0, 0.0, 1.5),
        Vec3::new(1.0, 1.0, 3.0),
        0.0,
        Surface {
            class: Class::Building,
            material: ids::CONCRETE,
            instance: 2,
        },
    );
    let mut lighting = SceneLighting::new(Lighting::Night, 0.0);
    lighting.lamps.push(lamp);
    Scene::from_mesh(
        SceneType::UrbanStreet,
        Lighting::Night,
        0,
        m,
        lighting,
        vec![Vec2::ZERO, Vec2::X],
        1.0,
    )
    .unwrap()
}

/// Ground samples at `points` (z = 0, normal up) seen from 10 m up, lamp-lit.
fn lamp_irradiance(world: &WorldAt, points: &[Vec3]) -> Vec<Vec3> {
    lamp_irradiance_facing(world, points, Vec3::Z)
}

/// Samples at `points` with the unit normal `normal`, seen from 10 m up,
/// lamp-lit.
fn lamp_irradiance_facing(world: &WorldAt, points: &[Vec3], normal: Vec3) -> Vec<Vec3> {
    let origin = Vec3::new(0.5, 0.5, 10.0);
    let samples = points
        .iter()
        .map(|p| {
            let d = *p - origin;
            GSample::hit(d.length(), d.normalize(), normal, ground())
        })
        .collect();
    let mut g = GBuffer {
        width: points.len() as u32,
        height: 1,
        origin_world_m: origin,
        samples,
    };
    g.add_lamp_light(world, FACE, ShadowSampling::EveryPixel);
    g.samples
        .iter()
        .map(|s| s.lamp_irradiance_rgb.unpack())
        .collect()
}

/// The unshadowed irradiance of `lights` on upward-facing ground at `p`.
fn inverse_square(lights: &[PointLight], p: Vec3) -> Vec3 {
    inverse_square_facing(lights, p, Vec3::Z)
}

/// The unshadowed irradiance of `lights` at `p` on a surface facing `normal`.
fn inverse_square_facing(lights: &[PointLight], p: Vec3, normal: Vec3) -> Vec3 {
    lights
        .iter()
        .map(|l| {
            let d = l.position_m - p;
            let dir = d.normalize();
            l.intensity_towards(-dir) * dir.dot(normal).max(0.0) / d.length_squared().max(0.25)
        })
        .sum()
}

/// Equal to the G-buffer's storage precision: lamp light is kept as RGB9E5
/// (`PackedRgb`), each channel within 2^-10 of the largest.
fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() <= 2e-3 * b.length() + 1e-7
}

#[test]
fn a_street_lamp_lights_by_the_inverse_square_law_and_its_pole_and_a_box_cast_shadows() {
    let mut scene = lamp_scene();
    let open = Vec3::new(3.0, 2.0, 0.0);
    // the lamp hangs 0.2 m off the pole towards +x: the pole shades -x
    let behind_pole = Vec3::new(-1.0, 0.0, 0.0);
    let beside_pole = Vec3::new(-1.0, 1.0, 0.0);
    let behind_box = Vec3::new(6.0, 0.0, 0.0);
    // on the line from the lamp to `open_far`, a quarter of the way, a person
    let open_far = Vec3::new(4.0, -6.0, 0.0);
    let points = [open, behind_pole, beside_pole, behind_box, open_far];
    let lamps = scene.lighting.lamps.clone();
    let e = lamp_irradiance(&WorldAt::new(&scene, 0.0), &points);
    eprintln!("{e:?}");
    assert!(close(e[0], inverse_square(&lamps, open)), "{}", e[0]);
    assert_eq!(e[1], Vec3::ZERO);
    assert!(close(e[2], inverse_square(&lamps, beside_pole)), "{}", e[2]);
    assert_eq!(e[3], Vec3::ZERO);
    assert!(close(e[4], inverse_square(&lamps, open_far)));
    // an actor is not in the lamp's map: its shadow is cast exactly
    let l = lamps[0].position_m;
    let at = open_far + (l - open_far) * 0.25;
    scene.actors.push(actors::operator(
        9,
        vec![(0.0, Vec3::new(at.x, at.y, 0.0), 0.0)],
    ));
    let e = lamp_irradiance(&WorldAt::new(&scene, 0.0), &points);
    assert_eq!(e[4], Vec3::ZERO, "the person's shadow");
    assert!(close(e[0], inverse_square(&lamps, open)));
}

/// One glossy ground sample at `p` seen from `origin`, lamp-lit: its glint.
fn lamp_glint(world: &WorldAt, origin: Vec3, p: Vec3) -> Vec3 {
    let d = p - origin;
    let paint = Surface {
        class: Class::Car,
        material: ids::CAR_PAINT,
        instance: 0,
    };
    let mut g = GBuffer {
        width: 1,
        height: 1,
        origin_world_m: origin,
        samples: vec![GSample::hit(d.length(), d.normalize(), Vec3::Z, paint)],
    };
    g.add_lamp_light(world, FACE, ShadowSampling::EveryPixel);
    g.samples[0].lamp_glint_rgb.unpack()
}

#[test]
fn a_glossy_surface_mirrors_the_lamp_unless_it_is_in_shadow() {
    let scene = lamp_scene();
    let world = WorldAt::new(&scene, 0.0);
    let lamp = scene.lighting.lamps[0];
    let roughness = kennel_scenes::material::material(ids::CAR_PAINT).roughness;
    // a camera on the line from the lamp's mirror image below the ground
    // through the point, so that the point mirrors the lamp into it
    let below = lamp.position_m * Vec3::new(1.0, 1.0, -1.0);
    let mirror_camera = |p: Vec3| p + (p - below) * 0.5;
    let open = Vec3::new(3.0, 2.0, 0.0);
    let o = mirror_camera(open);
    let got = lamp_glint(&world, o, open);
    let d = lamp.position_m - open;
    let want = lamp.intensity_rgb / d.length_squared()
        * kennel_render::shading::glint(Vec3::Z, (open - o).normalize(), d.normalize(), roughness);
    eprintln!("glint {got} (want {want})");
    assert!(want.x > 0.05, "{want}");
    assert!(close(got, want), "{got} vs {want}");
    // seen from the side, far off the mirror direction: much weaker
    let aside = lamp_glint(&world, open + Vec3::new(-6.0, 4.0, 2.0), open);
    assert!(aside.x < 0.05 * got.x, "{aside}");
    // behind the box the lamp is hidden: no glint either
    let hidden = Vec3::new(6.0, 0.0, 0.0);
    assert_eq!(
        lamp_glint(&world, mirror_camera(hidden), hidden),
        Vec3::ZERO
    );
}

/// The lamp scene without its street lamp and with a car at (-20, 10)
/// facing +x, standing still with its lights on; and where it stands.
fn car_with_lights_on() -> (Scene, Vec2) {
    let mut scene = lamp_scene();
    scene.lighting.lamps.clear();
    let start = Vec2::new(-20.0, 10.0);
    scene.actors.push(
        actors::driving_car(5, start, Vec2::X, 1e-6, 80.0, objects::CarSize::MODEL)
            .with_lights(objects::running_car_lights(objects::CarSize::MODEL)),
    );
    (scene, start)
}

#[test]
fn headlights_light_the_road_ahead_and_not_behind() {
    let (scene, start) = car_with_lights_on();
    let world = WorldAt::new(&scene, 0.0);
    assert_eq!(world.lighting.lamps.len(), 4);
    let ahead = Vec3::new(start.x + 12.0, start.y, 0.0);
    let aside = Vec3::new(start.x + 2.0, start.y + 12.0, 0.0);
    let behind = Vec3::new(start.x - 5.0, start.y, 0.0);
    let e = lamp_irradiance(&world, &[ahead, aside, behind]);
    eprintln!("{e:?}");
    let lights = &world.lighting.lamps;
    assert!(close(e[0], inverse_square(lights, ahead)));
    // 12 m ahead in the beam: brighter than the night sky (0.010)
    assert!(e[0].x > 0.01, "{}", e[0]);
    // outside the beams and beside the tail lights: nothing
    assert_eq!(e[1], Vec3::ZERO);
    // behind: only the dim red tail lights
    assert!(
        e[2].x > 0.0 && e[2].x < 1e-3 && e[2].z < e[2].x / 10.0,
        "{}",
        e[2]
    );
    assert!(close(e[2], inverse_square(lights, behind)));
}

#[test]
fn low_beams_light_a_wall_ahead_beneath_their_cut_off_and_a_32nd_as_much_above() {
    let (scene, start) = car_with_lights_on();
    let world = WorldAt::new(&scene, 0.0);
    let lights = &world.lighting.lamps;
    // a wall 15 m ahead, facing the car: knee high (2 degrees below the
    // lamps) and 3 m up (10 degrees above them)
    let wall = |z: f32| Vec3::new(start.x + 15.0, start.y, z);
    let points = [wall(0.3), wall(3.0)];
    let e = lamp_irradiance_facing(&world, &points, Vec3::NEG_X);
    eprintln!("{e:?}");
    for (p, e) in points.iter().zip(&e) {
        assert!(close(*e, inverse_square_facing(lights, *p, Vec3::NEG_X)));
    }
    // both inside the round beam's full cone (13 degrees off its axis at
    // most): the cut-off alone makes the difference, with the distances'
    // and angles' few per cent
    let ratio = e[1].x / e[0].x;
    assert!((0.028..0.033).contains(&ratio), "{ratio}");
    assert!(e[0].x > 0.03, "{}", e[0]);
}

/// Fraction of pixels whose anchored result equals the exact one.
fn agreement(scene: &Scene, t: f64) -> (f64, f64) {
    let p = scene.corridor_point_m(-7.5);
    let pose =
        Affine3A::from_translation(Vec3::new(p.x, p.y, scene.terrain_height_m(p.x, p.y) + 0.75));
    let world = WorldAt::new(scene, t);
    let rays = PalRenderer::new(4).pano_rays;
    let base = GBuffer::render(&world, &pose, &rays);
    let (mut exact, mut anchored) = (base.clone(), base);
    exact.add_shadows(
        &world,
        FACE / 4,
        ShadowSampling::EveryPixel,
        CameraLight::VISIBLE,
    );
    anchored.add_shadows(
        &world,
        FACE / 4,
        ShadowSampling::Anchored,
        CameraLight::VISIBLE,
    );
    let hits: Vec<usize> = (0..exact.samples.len())
        .filter(|&i| exact.samples[i].surface.is_some())
        .collect();
    let frac = |f: &dyn Fn(&GSample, &GSample) -> bool| {
        hits.iter()
            .filter(|&&i| f(&exact.samples[i], &anchored.samples[i]))
            .count() as f64
            / hits.len() as f64
    };
    (
        frac(&|a, b| a.sun_visible == b.sun_visible),
        frac(&|a, b| {
            close(
                b.lamp_irradiance_rgb.unpack(),
                a.lamp_irradiance_rgb.unpack(),
            )
        }),
    )
}

#[test]
fn anchored_shadow_sampling_agrees_with_testing_every_pixel() {
    let day = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 3).unwrap();
    let (sun, _) = agreement(&day, 4.0);
    let night = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 3).unwrap();
    let (_, lamps) = agreement(&night, 4.0);
    eprintln!("same sun visibility {sun:.5}, same lamp light {lamps:.5}");
    assert!(sun > 0.995, "{sun}");
    assert!(lamps > 0.99, "{lamps}");
}

/// An empty buffer (a frame whose edge samples all took a neighbour's
/// light) takes lamp light as a no-op, anchored or not: it panicked
/// ("chunk_size must not be zero") before.
#[test]
fn an_empty_buffer_takes_lamp_light_as_a_no_op() {
    let scene = lamp_scene();
    let world = WorldAt::new(&scene, 0.0);
    for sampling in [ShadowSampling::EveryPixel, ShadowSampling::Anchored] {
        let mut g = GBuffer {
            width: 0,
            height: 1,
            origin_world_m: Vec3::ZERO,
            samples: Vec::new(),
        };
        // (the property is that this returns: it panicked)
        g.add_lamp_light(&world, 64, sampling);
    }
}
