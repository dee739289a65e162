//! Edge supersampling: the pixels a silhouette crosses are found, and the
//! coverage their samples give is much closer to the true coverage (a 16 x 16
//! grid inside each pixel) than the centre sample's 0 or 1.

use glam::{Quat, Vec2, Vec3};
use kennel_render::antialias::{EdgeSamples, SubpixelLayout, POLARIZER_OFFSETS};
use kennel_render::gbuffer::{cast_sample, CameraRays, GBuffer};
use kennel_render::polar::polar_mosaic;
use kennel_render::shadows::CameraLight;
use kennel_scenes::class::Class;
use kennel_scenes::lighting::SceneLighting;
use kennel_scenes::material::ids;
use kennel_scenes::mesh::{Mesh, Surface};
use kennel_scenes::world::WorldAt;
use kennel_scenes::{Lighting, Scene, SceneType};

/// The edge samples of `g` with 64-texel lamp maps, the sun's shadows cast
/// by everything.
fn edge_samples(
    world: &WorldAt,
    rays: &CameraRays,
    g: &GBuffer,
    layout: SubpixelLayout,
    cast: &(dyn Fn(usize, Vec3) -> kennel_render::gbuffer::GSample + Sync),
) -> EdgeSamples {
    EdgeSamples::new(world, rays, g, 64, layout, CameraLight::VISIBLE, cast)
}

const W: u32 = 48;
const F_PX: f32 = 50.0;
const BOX: u16 = 7;

/// The camera-frame ray through image point (x, y) (pixel centres at +0.5):
/// a pinhole at the origin looking along +x, image x to -y, image y to -z.
fn ray(x: f32, y: f32) -> Vec3 {
    let c = W as f32 * 0.5;
    Vec3::new(F_PX, -(x - c), -(y - c)).normalize()
}

/// A day scene of mesh `m` alone.
fn day_scene(m: Mesh) -> Scene {
    day_scene_lit(m, SceneLighting::new(Lighting::Day, 0.0))
}

/// A day scene of mesh `m` alone under `lighting`.
fn day_scene_lit(m: Mesh, lighting: SceneLighting) -> Scene {
    Scene::from_mesh(
        SceneType::UrbanStreet,
        Lighting::Day,
        0,
        m,
        lighting,
        vec![Vec2::ZERO, Vec2::X],
        1.0,
    )
    .unwrap()
}

/// The pinhole's pixel rays, through the pixel centres.
fn pinhole_rays() -> CameraRays {
    CameraRays {
        width: W,
        height: W,
        dirs: (0..W * W)
            .map(|i| Some(ray((i % W) as f32 + 0.5, (i / W) as f32 + 0.5)))
            .collect(),
    }
}

/// A wall 12 m ahead and, 8 m ahead, a box rolled by 25 degrees so that its
/// edges cross the image at a slant.
fn scene() -> Scene {
    let mut m = Mesh::default();
    let wall = Surface {
        class: Class::Building,
        material: ids::CONCRETE,
        instance: 1,
    };
    m.add_quad(
        Vec3::new(12.0, 20.0, -20.0),
        Vec3::new(12.0, -20.0, -20.0),
        Vec3::new(12.0, -20.0, 20.0),
        Vec3::new(12.0, 20.0, 20.0),
        wall,
    );
    m.add_oriented_box(
        Vec3::new(8.0, 0.3, -0.2),
        Vec3::new(0.5, 2.2, 1.6),
        Quat::from_rotation_x(25f32.to_radians()),
        Surface {
            class: Class::Car,
            material: ids::CAR_PAINT,
            instance: BOX,
        },
    );
    day_scene(m)
}

#[test]
fn edge_samples_estimate_the_coverage_of_a_slanted_silhouette() {
    let scene = scene();
    let world = WorldAt::new(&scene, 0.0);
    let rays = pinhole_rays();
    let pose = glam::Affine3A::IDENTITY;
    let g = GBuffer::render(&world, &pose, &rays);
    let on_box = |s: &kennel_render::gbuffer::GSample| s.surface.is_some_and(|x| x.instance == BOX);
    let cast = |_: usize, d: Vec3| cast_sample(&world, Vec3::ZERO, d);
    let aa = edge_samples(&world, &rays, &g, SubpixelLayout::Spread, &cast);
    let (mut err_aa, mut err_centre, mut partial, mut found) = (0.0, 0.0, 0, 0);
    for i in 0..(W * W) as usize {
        let (x, y) = ((i % W as usize) as f32, (i / W as usize) as f32);
        // true coverage of the box: a 16 x 16 grid of rays inside the pixel
        let n = 16;
        let hits = (0..n * n)
            .filter(|k| {
                let (ox, oy) = ((k % n) as f32 + 0.5, (k / n) as f32 + 0.5);
                let d = ray(x + ox / n as f32, y + oy / n as f32);
                on_box(&cast_sample(&world, Vec3::ZERO, d))
            })
            .count();
        let truth = hits as f64 / (n * n) as f64;
        let centre = f64::from(u8::from(on_box(&g.samples[i])));
        let estimate = aa.mean(i, &g.samples[i], |s| f32::from(u8::from(on_box(s)))) as f64;
        if truth > 0.0 && truth < 1.0 {
            partial += 1;
            found += usize::from(aa.of_pixel(i).is_some());
            err_aa += (estimate - truth).abs();
            err_centre += (centre - truth).abs();
        } else if aa.of_pixel(i).is_none() {
            // away from the silhouette nothing changes
            assert_eq!(estimate, centre, "pixel {i}");
        }
    }
    let (err_aa, err_centre) = (err_aa / partial as f64, err_centre / partial as f64);
    eprintln!(
        "{partial} pixels on the silhouette, {found} supersampled; coverage error {err_aa:.3} with, {err_centre:.3} without; {} edge pixels in all",
        aa.edge_pixels()
    );
    assert!(partial > 40, "{partial}");
    // a pixel the silhouette barely touches may show no change at its centre and neighbours
    assert!(found as f64 >= 0.9 * partial as f64, "{found} of {partial}");
    assert!(err_aa < 0.6 * err_centre, "{err_aa} vs {err_centre}");
}

#[test]
fn a_plain_wall_has_no_edge_pixels() {
    let scene = scene();
    let world = WorldAt::new(&scene, 0.0);
    // a small field of view to the side of the box: only the wall
    let rays = CameraRays {
        width: 16,
        height: 16,
        dirs: (0..256)
            .map(|i| {
                Some(ray(
                    2.0 + (i % 16) as f32 * 0.2,
                    2.0 + (i / 16) as f32 * 0.2,
                ))
            })
            .collect(),
    };
    let g = GBuffer::render(&world, &glam::Affine3A::IDENTITY, &rays);
    assert!(g
        .samples
        .iter()
        .all(|s| s.surface.is_some_and(|x| x.instance == 1)));
    let cast = |_: usize, d: Vec3| cast_sample(&world, Vec3::ZERO, d);
    assert_eq!(
        edge_samples(&world, &rays, &g, SubpixelLayout::Spread, &cast).edge_pixels(),
        0
    );
}

/// A square 8 m ahead against the sky, facing the camera, turned by 25
/// degrees in its plane, the sun low behind the camera: neither the square
/// nor the sky polarizes light towards the camera much (the square is seen
/// within 25 degrees of its normal, where a matte surface's DoLP is below
/// 0.01; the sky around it within 15 degrees of the anti-solar point, where
/// Rayleigh skylight's DoLP is below 0.03), and they meet at slanted edges.
fn facing_planes() -> Scene {
    let mut m = Mesh::default();
    let surface = |material, instance| Surface {
        class: Class::Building,
        material,
        instance,
    };
    let turn = Quat::from_rotation_x(25f32.to_radians());
    let corner = |y: f32, z: f32| Vec3::new(8.0, 0.0, 0.0) + turn * Vec3::new(0.0, y, z);
    m.add_quad(
        corner(1.5, -1.5),
        corner(-1.5, -1.5),
        corner(-1.5, 1.5),
        corner(1.5, 1.5),
        surface(ids::PLASTER, 2),
    );
    let mut lighting = SceneLighting::new(Lighting::Day, 0.0);
    lighting.sun_direction = Vec3::NEG_X;
    day_scene_lit(m, lighting)
}

#[test]
fn polarizer_micro_pixels_see_their_own_quarter_and_edges_read_falsely_polarized() {
    let scene = facing_planes();
    let world = WorldAt::new(&scene, 0.0);
    let rays = pinhole_rays();
    let pose = glam::Affine3A::IDENTITY;
    let g = GBuffer::render(&world, &pose, &rays);
    let cast = |_: usize, d: Vec3| cast_sample(&world, Vec3::ZERO, d);
    let layout = SubpixelLayout::PolarizerQuadrants;
    let aa = edge_samples(&world, &rays, &g, layout, &cast);
    assert!(aa.edge_pixels() > 50, "{}", aa.edge_pixels());
    // each of an edge pixel's samples is its micro-pixel's centre ray, in
    // channel order 0, 45, 90, 135 deg (bottom-right, top-right, top-left, bottom-left)
    let mut split = Vec::new();
    for i in 0..(W * W) as usize {
        let Some(sub) = aa.of_pixel(i) else { continue };
        let (x, y) = ((i % W as usize) as f32 + 0.5, (i / W as usize) as f32 + 0.5);
        for (k, (ox, oy)) in POLARIZER_OFFSETS.iter().enumerate() {
            let want = cast_sample(&world, Vec3::ZERO, ray(x + ox, y + oy));
            assert_eq!(sub[k].surface, want.surface, "pixel {i} angle {k}");
            if want.surface.is_some() {
                assert!((sub[k].range_m - want.range_m).abs() < 1e-3 * want.range_m);
            }
        }
        split.push(sub.iter().any(|s| s.surface != sub[0].surface));
    }
    let lighting = &scene.lighting;
    // the image axes of `ray`: camera x = -world y, y = -world z, z = world x
    let cam = glam::Affine3A::from_mat3(glam::Mat3::from_cols(Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y));
    let mosaic = polar_mosaic(lighting, &g.samples, &aa, Vec3::ZERO, &cam, W, 3);
    // the same pixels with the four angles sharing the centre's sample
    let none = EdgeSamples::none();
    let shared = polar_mosaic(lighting, &g.samples, &none, Vec3::ZERO, &cam, W, 3);
    let dolp = |m: &[u8], i: usize| {
        let v: Vec<f64> = (0..4).map(|k| m[4 * i + k] as f64).collect();
        let (s0, s1, s2) = ((v[0] + v[1] + v[2] + v[3]) / 2.0, v[0] - v[2], v[1] - v[3]);
        (s1 * s1 + s2 * s2).sqrt() / s0.max(1.0)
    };
    let edge: Vec<usize> = (0..(W * W) as usize)
        .filter(|&i| aa.of_pixel(i).is_some())
        .collect();
    let at_split: Vec<usize> = edge
        .iter()
        .zip(&split)
        .filter(|(_, &s)| s)
        .map(|(&i, _)| i)
        .collect();
    assert!(at_split.len() > 20, "{}", at_split.len());
    let mean = |m: &[u8]| at_split.iter().map(|&i| dolp(m, i)).sum::<f64>() / at_split.len() as f64;
    let (own, common) = (mean(&mosaic), mean(&shared));
    // samples spread over the pixel are averaged for all four angles alike
    let spread = edge_samples(&world, &rays, &g, SubpixelLayout::Spread, &cast);
    let averaged = polar_mosaic(lighting, &g.samples, &spread, Vec3::ZERO, &cam, W, 3);
    assert!(mean(&averaged) < own / 4.0, "{} vs {own}", mean(&averaged));
    // with one sample per angle the split pixels polarize (0.61 here); with
    // the centre's shared by the four only the noise does (0.08, the same
    // noise in both)
    assert!(
        own > common + 0.3 && own > 4.0 * common,
        "{own} vs {common}"
    );
}

/// The lamp light the anti-aliasing gives its sub-pixel samples (the
/// centre's, a neighbour's or their own test's) against every sample's own
/// test, at night on the urban street through the polarization camera.
#[test]
fn at_night_off_centre_samples_take_lamp_light_close_to_their_own_tests() {
    use glam::{Affine3A, Mat3};
    use kennel_render::pinhole::PinholeModel;
    use kennel_render::shadows::ShadowSampling;
    let scene = Scene::generate(SceneType::UrbanStreet, Lighting::Night, 3).unwrap();
    let world = WorldAt::new(&scene, 4.0);
    let p = scene.corridor_point_m(-7.5);
    let ground = scene.terrain_height_m(p.x, p.y);
    let forward = Quat::from_rotation_z(0.4)
        * Quat::from_mat3(&Mat3::from_cols(Vec3::NEG_Y, Vec3::NEG_Z, Vec3::X));
    let pose = Affine3A::from_rotation_translation(forward, Vec3::new(p.x, p.y, ground + 0.5));
    let rays = kennel_render::pinhole_rays(&PinholeModel::polar(2));
    let mut g = GBuffer::render(&world, &pose, &rays);
    g.add_shadows(&world, 64, ShadowSampling::Anchored, CameraLight::VISIBLE);
    let origin = Vec3::from(pose.translation);
    let cast =
        |_: usize, d: Vec3| cast_sample(&world, origin, pose.transform_vector3(d).normalize());
    let aa = edge_samples(&world, &rays, &g, SubpixelLayout::Spread, &cast);
    // the sub-pixel samples with their lamp light as the anti-aliasing set
    // it, against each one's own lamp test
    let subs: Vec<_> = (0..g.samples.len())
        .filter_map(|i| aa.of_pixel(i))
        .flat_map(|sub| sub[1..].iter().copied())
        .filter(|x| x.surface.is_some())
        .collect();
    let mut own = GBuffer {
        width: subs.len() as u32,
        height: 1,
        origin_world_m: origin,
        samples: subs.clone(),
    };
    own.add_lamp_light(&world, 64, ShadowSampling::EveryPixel);
    let (mut diff, mut total, mut off) = (0.0f64, 0.0f64, 0usize);
    for (a, b) in subs.iter().zip(&own.samples) {
        let (a, b) = (
            a.lamp_irradiance_rgb.unpack(),
            b.lamp_irradiance_rgb.unpack(),
        );
        diff += (a - b).abs().element_sum() as f64;
        total += b.element_sum() as f64;
        off += usize::from((a - b).abs().max_element() > 0.1 * b.max_element().max(1e-3));
    }
    let share = off as f64 / subs.len() as f64;
    eprintln!(
        "{} sub-pixel samples on surfaces: lamp light off its own test by {:.4} of the total, {:.4} of them by over 10 %",
        subs.len(),
        diff / total,
        share
    );
    assert!(subs.len() > 5000, "{}", subs.len());
    assert!(total > 0.0, "no lamp light in the view");
    // measured: 0.046 of the total and 0.057 of the samples (taking the
    // centre's alone, the rule before the neighbours': 0.036 and 0.046)
    assert!(diff / total < 0.06, "{}", diff / total);
    assert!(share < 0.07, "{share}");
}
