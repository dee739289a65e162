//! The thermal camera at night sums no lamp light: its G-buffer keeps the
//! lamp fields zero, the visible-light camera's do not, and its images are
//! those made from the same G-buffer with the lamps' light summed, to the
//! byte (its radiometry reads none of it).

use glam::Vec3;
use kennel_render::antialias::{EdgeSamples, SubpixelLayout};
use kennel_render::gbuffer::{cast_sample, GSample};
use kennel_render::lidar::ScanPattern;
use kennel_render::planck::RadianceTable;
use kennel_render::shadows::{CameraLight, ShadowSampling};
use kennel_render::thermal::thermal_images;
use kennel_render::{Camera, SensorSuite};
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

mod common;
use common::looking;

/// Samples with some lamp light (irradiance or glint).
fn lamp_lit(samples: &[GSample]) -> usize {
    samples
        .iter()
        .filter(|s| {
            s.lamp_irradiance_rgb.unpack() != Vec3::ZERO || s.lamp_glint_rgb.unpack() != Vec3::ZERO
        })
        .count()
}

#[test]
fn the_thermal_camera_sums_no_lamp_light_and_its_images_need_none() {
    let scene = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 3).unwrap();
    let world = WorldAt::new(&scene, 0.0);
    let (a, b) = (scene.corridor_point_m(-10.0), scene.corridor_point_m(10.0));
    let eye = Vec3::new(a.x, a.y, scene.terrain_height_m(a.x, a.y) + 0.6);
    let pose = looking(eye, Vec3::new(b.x, b.y, eye.z - 0.5));
    let suite = SensorSuite::new(4, ScanPattern::Synthetic);

    let (polar, polar_aa, _) = suite.camera_gbuffer(Camera::Polar, &world, &pose);
    let lit = lamp_lit(&polar.samples);
    assert!(
        lit > polar.samples.len() / 10,
        "the lamps light {lit} of the polarization camera's {} pixels",
        polar.samples.len()
    );
    assert!(lamp_lit(&polar_aa.samples) > 0);

    let (thermal, thermal_aa, _) = suite.camera_gbuffer(Camera::Thermal, &world, &pose);
    assert_eq!(lamp_lit(&thermal.samples), 0);
    assert!(!thermal_aa.samples.is_empty());
    assert_eq!(lamp_lit(&thermal_aa.samples), 0);

    // the same G-buffer and edge samples (cast alike) with the lamps' light
    // summed give the same images
    let mut summed = thermal.clone();
    summed.add_lamp_light(&world, suite.lamp_face(), ShadowSampling::Anchored);
    assert!(lamp_lit(&summed.samples) > summed.samples.len() / 10);
    let rays = suite.camera_rays(Camera::Thermal);
    let origin = Vec3::from(pose.translation);
    let cast =
        |_: usize, d: Vec3| cast_sample(&world, origin, pose.transform_vector3(d).normalize());
    let edges = |g, light| {
        EdgeSamples::new(
            &world,
            rays,
            g,
            suite.lamp_face(),
            SubpixelLayout::Spread,
            light,
            &cast,
        )
    };
    let lamps_too = CameraLight {
        lamps: true,
        ..CameraLight::THERMAL
    };
    let (aa_without, aa_with) = (
        edges(&thermal, CameraLight::THERMAL),
        edges(&summed, lamps_too),
    );
    assert_eq!(lamp_lit(&aa_without.samples), 0);
    assert!(lamp_lit(&aa_with.samples) > 0);
    let table = RadianceTable::default();
    let images = |g, aa| thermal_images(&table, &scene.lighting, g, aa, 1, 2);
    let (without, with) = (images(&thermal, &aa_without), images(&summed, &aa_with));
    assert_eq!(without.raw_ck, with.raw_ck);
    assert_eq!(without.agc, with.agc);
}
