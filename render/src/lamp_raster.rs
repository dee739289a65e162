//! The street lamps' shadow cube maps made by the CPU rasterizer.
//!
//! A map ([`kennel_scenes::lamp_shadow`]) holds, per texel of six cube faces
//! around a lamp, the range to the first static surface through the texel's
//! centre. Casting one BVH ray per texel costs 9.4 M rays per night scene at
//! 512 texels a face. Here each face is a 90-degree view rasterized like a
//! camera's ([`crate::raster::rasterize_view`]: the nearest triangle at each
//! texel centre), and the texel's range is that triangle's plane along the
//! centre's ray; a ray grazing its plane is cast against the BVH instead.
//! The rasterizer and the ray agree on the triangle but at texel centres on
//! an edge, where both triangles give the same range; a test compares the
//! maps with the cast ones.

use crate::raster::{rasterize_view, view_from_world};
use crate::resolve::static_planes;
use crate::views::View;
use glam::{Affine3A, Mat3, Vec3};
use kennel_scenes::lamp_shadow::{texel_direction, LampDepthMap, LAMP_RANGE_M};
use kennel_scenes::Scene;
use rayon::prelude::*;

/// The view of cube face `face` of a map with `n` texels a side: it looks
/// along +-axis face/2, its columns follow axis (face/2 + 1) % 3 and its rows
/// axis (face/2 + 2) % 3, so that texel (column, row) is the map's.
fn face_view(face: usize, n: u32) -> View {
    let axis = |k: usize| Vec3::AXES[k % 3];
    let sign = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    let a = face / 2;
    View {
        // image y is up and row 0 the top: y = -(the rows' axis)
        camera_from_view: Mat3::from_cols(axis(a + 1), -axis(a + 2), axis(a) * sign),
        u0: -1.0,
        u1: 1.0,
        v0: -1.0,
        v1: 1.0,
        width: n,
        height: n,
    }
}

/// The shadow cube maps of the scene's lamps (`lighting.lamps`, in order),
/// `face` texels a side, for [`Scene::lamp_depth_maps_with`].
pub fn lamp_depth_maps(scene: &Scene, face: u32) -> Vec<LampDepthMap> {
    let triangles = scene.mesh.triangles_m();
    let planes = static_planes(scene);
    let n = face as usize;
    scene
        .lighting
        .lamps
        .iter()
        .map(|lamp| {
            let center_m = lamp.position_m;
            let world_from_lamp = Affine3A::from_translation(center_m);
            let mut range_m = Vec::with_capacity(6 * n * n);
            for f in 0..6 {
                let view = face_view(f, face);
                let vfw = view_from_world(&world_from_lamp, view.camera_from_view);
                let ids = rasterize_view(&view, &vfw, &[&triangles]);
                range_m.par_extend(ids.par_iter().enumerate().map(|(j, &id)| {
                    if id == 0 {
                        return f32::INFINITY;
                    }
                    let d = texel_direction(face, f * n * n + j);
                    planes[id as usize - 1]
                        .range_m(center_m, d)
                        .or_else(|| scene.cast_ray(center_m, d, LAMP_RANGE_M).map(|h| h.range_m))
                        .filter(|&t| t <= LAMP_RANGE_M)
                        .unwrap_or(f32::INFINITY)
                }));
            }
            LampDepthMap {
                center_m,
                face,
                range_m,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use kennel_scenes::{Lighting, SceneType};

    #[test]
    fn face_views_put_each_texel_centre_on_the_maps_direction() {
        let n = 8u32;
        for f in 0..6 {
            let view = face_view(f, n);
            for j in 0..(n * n) as usize {
                let d = texel_direction(n, f * (n * n) as usize + j);
                let texel = view.texel(view.camera_from_view.transpose() * d);
                assert_eq!(
                    texel,
                    Some(((j % 8) as u32, (j / 8) as u32)),
                    "face {f} texel {j}"
                );
            }
        }
    }

    #[test]
    fn rasterized_maps_match_the_cast_maps() {
        let (mut same, mut n) = (0usize, 0usize);
        for t in SceneType::ALL {
            let scene = Scene::generate(t, Lighting::Night, 3).unwrap();
            let face = 48;
            let raster = lamp_depth_maps(&scene, face);
            assert_eq!(raster.len(), scene.lighting.lamps.len());
            for (r, lamp) in raster.iter().zip(&scene.lighting.lamps) {
                let cast = LampDepthMap::build(&scene, lamp.position_m, face);
                assert_eq!((r.center_m, r.face), (cast.center_m, cast.face));
                for (a, b) in r.range_m.iter().zip(&cast.range_m) {
                    n += 1;
                    same += usize::from(a == b || (a - b).abs() <= 1e-4 * b.min(*a));
                }
            }
        }
        assert!(n > 100_000, "{n} texels: the scenes have lamps");
        // the rest: texel centres on a silhouette, where the two tell
        // different triangles apart
        let agree = same as f64 / n as f64;
        eprintln!("rasterized lamp maps: {agree:.6} of {n} texels as cast");
        assert!(agree > 0.9999, "{agree} of {n} texels");
    }
}
