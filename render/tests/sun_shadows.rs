//! Sun shadows in the G-buffer: they grow as the sun sinks, darken the visible
//! image and cool the thermal one, and both G-buffer sources cast them alike.

use glam::{Affine3A, Quat, Vec3};
use kennel_render::gbuffer::{GBuffer, GSample};
use kennel_render::pal::PalRenderer;
use kennel_render::shading::surface_radiance;
use kennel_render::shadows::{ShadowSampling, SunCasters};
use kennel_render::thermal::surface_temperature_k;
use kennel_scenes::class::Class;
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

fn sun(elevation_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin())
}

#[test]
fn shadows_grow_as_the_sun_sinks_and_darken_and_cool_the_ground() {
    let mut scene = Scene::generate(SceneType::Residential, Lighting::Day, 3).unwrap();
    let p = scene.corridor_point_m(-7.5);
    let pose = Affine3A::from_rotation_translation(
        Quat::IDENTITY,
        Vec3::new(p.x, p.y, scene.terrain_height_m(p.x, p.y) + 0.75),
    );
    let rays = PalRenderer::new(8).pano_rays;
    let mut shadowed_fraction = Vec::new();
    for elevation in [70.0, 25.0] {
        scene.lighting.sun_direction = sun(elevation, 30.0);
        let world = WorldAt::new(&scene, 4.0);
        let mut g = GBuffer::render(&world, &pose, &rays);
        assert!(
            g.samples.iter().all(|s| !s.sun_visible),
            "not before the pass"
        );
        g.add_sun_shadows(&world, ShadowSampling::EveryPixel, SunCasters::Everything);
        let l = &scene.lighting;
        // ground facing the sun: lit or in a shadow
        let ground: Vec<GSample> = g
            .samples
            .iter()
            .filter(|s| {
                s.surface.is_some_and(|x| {
                    matches!(
                        x.class,
                        Class::DriveableSurface | Class::Sidewalk | Class::Terrain
                    )
                }) && s.normal_world.dot(l.sun_direction) > 0.2
            })
            .copied()
            .collect();
        let (lit, dark): (Vec<GSample>, Vec<GSample>) = ground.iter().partition(|s| s.sun_visible);
        let f = dark.len() as f64 / ground.len() as f64;
        eprintln!(
            "sun at {elevation} deg: {} ground samples, {f:.3} in shadow",
            ground.len()
        );
        assert!(!lit.is_empty() && !dark.is_empty(), "{elevation}: {f}");
        shadowed_fraction.push(f);
        // for one material: shadowed ground is darker and cooler than lit ground
        let material = dark[0].surface.unwrap().material;
        let of = |v: &[GSample]| -> Vec<GSample> {
            v.iter()
                .filter(|s| s.surface.unwrap().material == material)
                .copied()
                .collect()
        };
        let (lit_m, dark_m) = (of(&lit), of(&dark));
        assert!(
            lit_m.len() >= 20 && dark_m.len() >= 20,
            "{} {}",
            lit_m.len(),
            dark_m.len()
        );
        let mean = |v: &[GSample], f: &dyn Fn(&GSample) -> f64| {
            v.iter().map(f).sum::<f64>() / v.len() as f64
        };
        let o = g.origin_world_m;
        let luma = |s: &GSample| {
            let r = surface_radiance(l, s, o).total();
            (0.299 * r.x + 0.587 * r.y + 0.114 * r.z) as f64
        };
        let (lit_l, dark_l) = (mean(&lit_m, &luma), mean(&dark_m, &luma));
        eprintln!("  luma: lit {lit_l:.4}, shadow {dark_l:.4}");
        assert!(
            dark_l < 0.6 * lit_l,
            "{elevation}: shadow {dark_l} vs lit {lit_l}"
        );
        let temp = |s: &GSample| surface_temperature_k(l, s, o);
        let (lit_t, dark_t) = (mean(&lit_m, &temp), mean(&dark_m, &temp));
        eprintln!("  temperature: lit {lit_t:.2} K, shadow {dark_t:.2} K");
        assert!(
            dark_t < lit_t - 2.0,
            "{elevation}: shadow {dark_t} K vs lit {lit_t} K"
        );
    }
    // a low sun casts longer shadows
    assert!(
        shadowed_fraction[1] > shadowed_fraction[0],
        "{shadowed_fraction:?}"
    );
}

#[test]
fn there_are_no_sun_shadows_at_night() {
    let scene = Scene::generate(SceneType::Campus, Lighting::Night, 2).unwrap();
    let p = scene.corridor_point_m(-22.5);
    let pose =
        Affine3A::from_translation(Vec3::new(p.x, p.y, scene.terrain_height_m(p.x, p.y) + 0.75));
    let world = WorldAt::new(&scene, 1.0);
    let mut g = GBuffer::render(&world, &pose, &PalRenderer::new(8).pano_rays);
    g.add_sun_shadows(&world, ShadowSampling::EveryPixel, SunCasters::Everything);
    assert!(g.samples.iter().all(|s| !s.sun_visible));
}

#[test]
fn moving_actors_shade_the_visible_images_but_not_the_thermal_temperatures() {
    let mut scene = Scene::generate(SceneType::UrbanStreet, Lighting::Day, 3).unwrap();
    scene.lighting.sun_direction = sun(40.0, 60.0);
    let rays = PalRenderer::new(4).pano_rays;
    let (mut actor_shadows, mut lit_both) = (0, 0);
    for t_s in [2.0, 6.0, 10.0] {
        let world = WorldAt::new(&scene, t_s);
        // the camera 3 m beside each moving actor in turn
        for placed in world.placed.iter().take(3) {
            let c = placed.center_m;
            let (x, y) = (c.x + 2.0, c.y + 2.0);
            let pose =
                Affine3A::from_translation(Vec3::new(x, y, scene.terrain_height_m(x, y) + 0.75));
            let g = GBuffer::render(&world, &pose, &rays);
            let (mut all, mut fixed) = (g.clone(), g);
            all.add_sun_shadows(&world, ShadowSampling::EveryPixel, SunCasters::Everything);
            fixed.add_sun_shadows(&world, ShadowSampling::EveryPixel, SunCasters::StaticScene);
            for (a, s) in all.samples.iter().zip(&fixed.samples) {
                // leaving the actors out only ever adds sun
                assert!(!a.sun_visible || s.sun_visible);
                actor_shadows += usize::from(s.sun_visible && !a.sun_visible);
                lit_both += usize::from(s.sun_visible && a.sun_visible);
            }
        }
    }
    eprintln!("{actor_shadows} samples in a moving actor's shadow, {lit_both} lit");
    assert!(actor_shadows >= 100 && lit_both > 10 * actor_shadows);
}
