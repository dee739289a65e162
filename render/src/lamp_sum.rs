//! The lamp light of four pixels at once: the per-pixel sum over a tile's
//! lamps ([`crate::shadows`]) with the pixels in the lanes of `Vec4`s (SSE
//! on x86-64).
//!
//! The pixels of one tile share its lamp list, and nearly every lamp of a
//! list lights every pixel (96 % of the pairs on the urban street at
//! night), so the lanes rarely compute for nothing. Each lane does the
//! scalar sum's arithmetic in its order (IEEE additions, products,
//! quotients and square roots, no fused multiply-adds) and takes a lamp
//! under the same tests, so the light is the same to the bit; a test
//! compares every lane with the scalar sum. The glint's c^m stays a scalar
//! `powf` per lane, for the glossy materials' lanes that reach it.

use crate::gbuffer::GSample;
use crate::shading::{lobe_exponent, mirror};
use crate::shadows::{Lamp, LAMP_NEGLIGIBLE_IRRADIANCE, NEGLIGIBLE_LOBE, TESTED_LAMPS};
use glam::{BVec4A, Vec3, Vec4};
use kennel_scenes::material::material;

/// Up to four pixels of one tile, a lane each.
pub(crate) struct PixelLanes {
    p: [Vec4; 3],
    n: [Vec4; 3],
    /// Lanes with a pixel to light.
    active: BVec4A,
    /// Per lane, bit k: lamp k is blocked.
    blocked: [u64; 4],
    /// Lanes of glossy materials (specular fraction above zero), with their
    /// lobe exponent m, (m + 2) / 2 pi and mirror direction.
    glossy: BVec4A,
    exponent: Vec4,
    norm: Vec4,
    mirror: [Vec4; 3],
}

/// The lanes' values of one component of four vectors.
fn lanes(v: [Vec3; 4], c: usize) -> Vec4 {
    Vec4::new(v[0][c], v[1][c], v[2][c], v[3][c])
}

impl PixelLanes {
    /// The lanes of `pixels`: a sample and its blocked lamps, or None for a
    /// lane left dark (sky, no shadow test, past the row's end).
    pub fn new(origin: Vec3, pixels: [Option<(&GSample, u64)>; 4]) -> PixelLanes {
        let (mut p, mut n, mut m) = ([Vec3::ZERO; 4], [Vec3::ZERO; 4], [Vec3::ZERO; 4]);
        let (mut exponent, mut norm) = ([0.0f32; 4], [0.0f32; 4]);
        let (mut active, mut glossy, mut blocked) = ([false; 4], [false; 4], [0u64; 4]);
        for (k, px) in pixels.iter().enumerate() {
            let Some((s, b)) = px else {
                continue;
            };
            (p[k], n[k], blocked[k], active[k]) = (s.point_m(origin), s.normal_world, *b, true);
            let gloss = s
                .surface
                .map(|x| material(x.material))
                .filter(|x| x.specular_fraction > 0.0);
            if let Some(mat) = gloss {
                let e = lobe_exponent(mat.roughness);
                (exponent[k], norm[k]) = (e, (e + 2.0) / std::f32::consts::TAU);
                (m[k], glossy[k]) = (mirror(s.dir_world, s.normal_world), true);
            }
        }
        let mask = |b: [bool; 4]| BVec4A::new(b[0], b[1], b[2], b[3]);
        PixelLanes {
            p: [lanes(p, 0), lanes(p, 1), lanes(p, 2)],
            n: [lanes(n, 0), lanes(n, 1), lanes(n, 2)],
            active: mask(active),
            blocked,
            glossy: mask(glossy),
            exponent: Vec4::from_array(exponent),
            norm: Vec4::from_array(norm),
            mirror: [lanes(m, 0), lanes(m, 1), lanes(m, 2)],
        }
    }

    /// Lanes for which lamp `k` is not blocked.
    fn unblocked(&self, k: usize) -> BVec4A {
        if k >= TESTED_LAMPS {
            return self.active;
        }
        let free = |i: usize| self.blocked[i] & (1u64 << k) == 0;
        self.active & BVec4A::new(free(0), free(1), free(2), free(3))
    }
}

/// (a . b) of lane vectors, summed in glam's order (x, then y, then z).
#[inline(always)]
fn dot(a: [Vec4; 3], b: [Vec4; 3]) -> Vec4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Per lane, the lamp irradiance and glint of `crate::shadows::lamp_light`
/// over the tile's `lamps` (indices into `all`).
pub(crate) fn lamp_light4(px: &PixelLanes, all: &[Lamp], tile: &[u16]) -> [(Vec3, Vec3); 4] {
    let splat = Vec4::splat;
    let min = splat(LAMP_NEGLIGIBLE_IRRADIANCE);
    let log_negligible = splat(NEGLIGIBLE_LOBE.ln());
    let (mut e, mut g) = ([Vec4::ZERO; 3], [Vec4::ZERO; 3]);
    for &k in tile {
        let k = k as usize;
        let lamp = &all[k];
        let mut ok = px.unblocked(k);
        if !ok.any() {
            continue;
        }
        // Lamp::reach, lane by lane
        let pos = lamp.position_m;
        let d = [
            splat(pos.x) - px.p[0],
            splat(pos.y) - px.p[1],
            splat(pos.z) - px.p[2],
        ];
        let along_n = dot(px.n, d);
        ok &= along_n.cmpgt(Vec4::ZERO);
        let r2 = dot(d, d);
        let falloff = r2.max(splat(0.25));
        ok &= r2.cmpge(splat(1e-6)) & splat(lamp.peak).cmpge(min * falloff);
        // a spot's axis and cut-off in every lane
        let spot = lamp.light.spot.map(|s| {
            let axis = [splat(s.axis.x), splat(s.axis.y), splat(s.axis.z)];
            (axis, splat(s.cos_cutoff))
        });
        if let Some((axis, cc)) = spot {
            let c_r = -dot(d, axis);
            ok &= c_r.cmpgt(Vec4::ZERO) & (c_r * c_r).cmpgt(cc * cc * r2);
        }
        if !ok.any() {
            continue;
        }
        let inv_r = Vec4::ONE / r2.sqrt();
        let dir = [d[0] * inv_r, d[1] * inv_r, d[2] * inv_r];
        let i = lamp.light.intensity_rgb;
        let mut intensity = [splat(i.x), splat(i.y), splat(i.z)];
        if let Some((axis, cc)) = spot {
            // Spot::falloff of the cosine off the beam's axis
            let c = -dot(dir, axis);
            let x = ((c - cc) * splat(lamp.inv_spot_span)).min(Vec4::ONE);
            let f = Vec4::select(
                c.cmple(cc),
                Vec4::ZERO,
                x * x * (splat(3.0) - splat(2.0) * x),
            );
            // BeamCutoff::factor of the direction's elevation
            let f = match lamp.light.spot.and_then(|s| s.horizon) {
                None => f,
                Some(h) => {
                    let up = [splat(h.up.x), splat(h.up.y), splat(h.up.z)];
                    let s = -dot(dir, up);
                    let x = ((s - splat(h.sin_full)) * splat(h.inverse_span)).min(Vec4::ONE);
                    let dim = Vec4::ONE
                        - splat(1.0 - h.above_fraction) * (x * x * (splat(3.0) - splat(2.0) * x));
                    let g = Vec4::select(s.cmple(splat(h.sin_full)), Vec4::ONE, dim);
                    Vec4::select(f.cmpgt(Vec4::ZERO), f * g, f)
                }
            };
            intensity = intensity.map(|v| v * f);
        }
        let inv_falloff = Vec4::select(r2.cmpgt(splat(0.25)), inv_r * inv_r, splat(4.0));
        let s = along_n * inv_r * inv_falloff;
        let ek = intensity.map(|v| v * s);
        ok &= ek[0].max(ek[1].max(ek[2])).cmpge(min);
        for c in 0..3 {
            e[c] = Vec4::select(ok, e[c] + ek[c], e[c]);
        }
        // the glint of the lanes with a glossy material
        let shine = ok & px.glossy;
        if !shine.any() {
            continue;
        }
        let c = dot(px.mirror, dir);
        let shine =
            shine & c.cmpgt(Vec4::ZERO) & (px.exponent * (c - Vec4::ONE)).cmpge(log_negligible);
        if !shine.any() {
            continue;
        }
        let (ca, ma) = (c.to_array(), px.exponent.to_array());
        // matte lobes (m = 1) have c^m = c exactly
        let lobe = Vec4::from_array(std::array::from_fn(|l| {
            if !shine.test(l) {
                0.0
            } else if ma[l] == 1.0 {
                ca[l]
            } else {
                ca[l].powf(ma[l])
            }
        }));
        let t = px.norm * lobe;
        for c in 0..3 {
            g[c] = Vec4::select(shine, g[c] + ek[c] * t, g[c]);
        }
    }
    std::array::from_fn(|l| {
        let lane = |v: &[Vec4; 3]| Vec3::new(v[0][l], v[1][l], v[2][l]);
        (lane(&e), lane(&g))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shadows::lamp_light;
    use kennel_scenes::lighting::{BeamCutoff, PointLight, Spot};
    use kennel_scenes::material::MATERIALS;
    use kennel_scenes::mesh::Surface;
    use kennel_scenes::Class;
    use rand::{Rng, SeedableRng};

    #[test]
    fn four_lanes_give_the_scalar_sums_light_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let unit = |rng: &mut rand_chacha::ChaCha8Rng| {
            Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize()
        };
        let origin = Vec3::new(1.0, -2.0, 0.7);
        let (mut lit, mut glints, mut compared) = (0usize, 0usize, 0usize);
        let (mut dimmed, mut in_band) = (0usize, 0usize);
        for round in 0..300 {
            // lamps near and far, bright and faint, omni and spots, some
            // beyond the 64 with shadow bits
            let lamps: Vec<Lamp> = (0..rng.random_range(1..80))
                .map(|_| {
                    let position_m = Vec3::new(
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-60.0..60.0),
                        rng.random_range(-1.0..8.0),
                    );
                    let intensity_rgb =
                        Vec3::new(1.0, 0.9, 0.7) * 10f32.powf(rng.random_range(-4.0..1.5));
                    let spot = rng.random_bool(0.4).then(|| {
                        let cos_cutoff = rng.random_range(0.3..0.95);
                        let horizon = rng.random_bool(0.5).then(|| {
                            let cut = rng.random_range(-0.3..0.3f32);
                            BeamCutoff::new(
                                unit(&mut rng),
                                cut - rng.random_range(0.05..0.3),
                                cut,
                                rng.random_range(0.0..0.2),
                            )
                        });
                        Spot {
                            axis: unit(&mut rng),
                            cos_full: cos_cutoff + rng.random_range(0.01..0.05),
                            cos_cutoff,
                            horizon,
                        }
                    });
                    Lamp::new(&PointLight {
                        position_m,
                        intensity_rgb,
                        spot,
                    })
                })
                .collect();
            let tile: Vec<u16> = (0..lamps.len() as u16)
                .filter(|_| rng.random_bool(0.8))
                .collect();
            // four pixels on materials of every kind, some lanes dark
            let samples: Vec<GSample> = (0..4)
                .map(|_| {
                    let dir = unit(&mut rng);
                    let mut n = unit(&mut rng);
                    if n.dot(dir) > 0.0 {
                        n = -n;
                    }
                    let surface = Surface {
                        class: Class::Building,
                        material: rng.random_range(0..MATERIALS.len()) as u16,
                        instance: 0,
                    };
                    GSample::hit(rng.random_range(0.3..40.0), dir, n, surface)
                })
                .collect();
            let blocked: Vec<u64> = (0..4)
                .map(|_| rng.random::<u64>() & rng.random::<u64>())
                .collect();
            let dark = round % 3;
            let pixels: [Option<(&GSample, u64)>; 4] =
                std::array::from_fn(|l| (l != dark).then(|| (&samples[l], blocked[l])));
            let got = lamp_light4(&PixelLanes::new(origin, pixels), &lamps, &tile);
            for l in 0..4 {
                if l == dark {
                    assert_eq!(got[l], (Vec3::ZERO, Vec3::ZERO));
                    continue;
                }
                let want = lamp_light(&samples[l], origin, &lamps, &tile, blocked[l]);
                assert_eq!(
                    (
                        got[l].0.to_array().map(f32::to_bits),
                        got[l].1.to_array().map(f32::to_bits)
                    ),
                    (
                        want.0.to_array().map(f32::to_bits),
                        want.1.to_array().map(f32::to_bits)
                    ),
                    "round {round}, lane {l}"
                );
                compared += 1;
                lit += usize::from(want.0 != Vec3::ZERO);
                glints += usize::from(want.1 != Vec3::ZERO);
                // the pixel's point inside a low beam facing it: dimmed by
                // the cut-off, and in its soft band
                let p = origin + samples[l].dir_world * samples[l].range_m;
                for &k in &tile {
                    let light = &lamps[k as usize].light;
                    let (Some(spot), d) = (light.spot, p - light.position_m) else {
                        continue;
                    };
                    let Some(h) = spot.horizon else { continue };
                    let from_light = d.normalize();
                    if from_light.dot(spot.axis) > spot.cos_cutoff
                        && samples[l].normal_world.dot(-d) > 0.0
                    {
                        let e = from_light.dot(h.up);
                        dimmed += usize::from(e > h.sin_full);
                        in_band += usize::from(e > h.sin_full && e < h.sin_cut);
                    }
                }
            }
        }
        // the cases were all there: lit pixels, glints, and dark ones; low
        // beams' light dimmed above their cut-off and in its soft band
        assert!(
            lit > compared / 2 && glints > compared / 10 && lit < compared,
            "{lit} {glints} {compared}"
        );
        assert!(dimmed > 100 && in_band > 20, "{dimmed} {in_band}");
    }
}
