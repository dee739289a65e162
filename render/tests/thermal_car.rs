//! A running car in the thermal camera: the bonnet and grille over the
//! engine read warmer than its paint, the tailpipe hottest, its tyres warmer
//! than a parked car's; by day and at night.

use glam::Vec3;
use kennel_render::antialias::EdgeSamples;
use kennel_render::gbuffer::GBuffer;
use kennel_render::pinhole::PinholeModel;
use kennel_render::pinhole_rays;
use kennel_render::planck::RadianceTable;
use kennel_render::shadows::{CameraLight, ShadowSampling};
use kennel_render::thermal::thermal_images;
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::{ids, MaterialId};
use kennel_scenes::mesh::{Mesh, Surface};
use kennel_scenes::objects::{car, running_car, CarSize};
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Class, Lighting, Scene, SceneType};
use std::collections::BTreeMap;

mod common;
use common::looking;

/// Asphalt, a running car at the origin facing +x and a parked one beside it.
fn scene(lighting: Lighting) -> Scene {
    let mut m = Mesh::default();
    let road = Surface {
        class: Class::DriveableSurface,
        material: ids::ASPHALT,
        instance: 0,
    };
    let corner = |x: f32, y: f32| Vec3::new(x, y, 0.0);
    m.add_quad(
        corner(-40.0, -40.0),
        corner(40.0, -40.0),
        corner(40.0, 40.0),
        corner(-40.0, 40.0),
        road,
    );
    running_car(&mut m, Vec3::ZERO, 0.0, CarSize::MODEL, 1);
    car(
        &mut m,
        Vec3::new(0.0, 3.0, 0.0),
        0.0,
        ids::CAR_PAINT,
        CarSize::MODEL,
        2,
    );
    let l = SceneLighting::new(lighting, 0.7);
    Scene::from_mesh(SceneType::UrbanStreet, lighting, 0, m, l, vec![], 1.0).unwrap()
}

/// Per material seen from `eye`, the brightness temperatures (K) of its
/// pixels in the thermal camera's 16-bit image (noise and vignetting in).
fn seen(scene: &Scene, eye: Vec3) -> BTreeMap<MaterialId, Vec<f64>> {
    let world = WorldAt::new(scene, 0.0);
    let rays = pinhole_rays(&PinholeModel::thermal(2));
    let mut g = GBuffer::render(&world, &looking(eye, Vec3::new(0.0, 1.5, 0.7)), &rays);
    g.add_shadows(&world, 64, ShadowSampling::EveryPixel, CameraLight::THERMAL);
    let table = RadianceTable::default();
    let images = thermal_images(&table, &scene.lighting, &g, &EdgeSamples::none(), 1, 2);
    let mut out: BTreeMap<MaterialId, Vec<f64>> = BTreeMap::new();
    for (s, &ck) in g.samples.iter().zip(&images.raw_ck) {
        if let Some(surface) = s.surface {
            out.entry(surface.material)
                .or_default()
                .push(ck as f64 * 0.01);
        }
    }
    out
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn a_running_cars_engine_tailpipe_and_tyres_read_warm() {
    for lighting in [Lighting::Day, Lighting::Night] {
        let s = scene(lighting);
        // from ahead and above on the left, then from behind, low
        let front = seen(&s, Vec3::new(7.0, -5.0, 3.0));
        let rear = seen(&s, Vec3::new(-6.0, -3.0, 0.6));
        let at = |m: &BTreeMap<MaterialId, Vec<f64>>, id: MaterialId| {
            let px = m
                .get(&id)
                .unwrap_or_else(|| panic!("{lighting:?}: material {id} not seen"));
            assert!(
                px.len() >= 8,
                "{lighting:?}: material {id}: {} pixels",
                px.len()
            );
            median(px)
        };
        let (hood, paint) = (
            at(&front, ids::HOOD_RUNNING),
            at(&front, ids::CAR_PAINT_RUNNING),
        );
        let (tyre, parked_tyre) = (at(&front, ids::TYRE_RUNNING), at(&front, ids::TYRE));
        let pipe = at(&rear, ids::EXHAUST_RUNNING);
        assert!(
            hood > paint + 5.0,
            "{lighting:?}: bonnet {hood} K, paint {paint} K"
        );
        assert!(
            pipe > hood + 25.0,
            "{lighting:?}: tailpipe {pipe} K, bonnet {hood} K"
        );
        assert!(
            tyre > parked_tyre + 5.0,
            "{lighting:?}: tyres {tyre} K, a parked car's {parked_tyre} K"
        );
    }
}
