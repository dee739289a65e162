//! Lighting as scene data: the sun and sky by day, lamps and lit windows by night.

use crate::scene_type::Lighting;
use glam::Vec3;

/// A point light (street lamp, vehicle light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position in the world frame (m) (in the actor's frame for an actor's lights).
    pub position_m: Vec3,
    /// Radiant intensity, linear RGB (arbitrary units, ~1 lights a surface at 1 m
    /// like the sun); on the beam's axis for a spot.
    pub intensity_rgb: Vec3,
    /// A beam (headlights, tail lights); `None` shines alike in every direction.
    pub spot: Option<Spot>,
}

/// A light's beam: full intensity within `cos_full` of the axis, falling
/// smoothly to zero at `cos_cutoff`, and dimmed above a low beam's
/// horizontal cut-off where it has one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Unit axis of the beam (same frame as the light's position).
    pub axis: Vec3,
    pub cos_full: f32,
    pub cos_cutoff: f32,
    /// A low beam's cut-off line; `None` for a round beam.
    pub horizon: Option<BeamCutoff>,
}

/// A low beam's cut-off: beneath a line just below the lamp's horizontal
/// the beam is at full strength, above it at `above_fraction` of that, with
/// a smoothstep between the two elevations. UN ECE Regulation No. 112 (class
/// B passing beam) aims the cut-off's horizontal part 0.57 degrees below
/// the horizontal, the line where the intensity falls fastest. Above it the
/// regulation's limits are low: at most 350 cd at B50L (0.57 degrees up,
/// where an oncoming driver's eyes are) and 625 cd in zone III, above the
/// horizontal. Beneath it a hot spot must give at least 10,100 cd at 50R
/// and 75R, and real lamps give some 20,000-40,000. So the light above
/// the line is a few percent of the light beneath; the 32nd kennel's cars
/// use is kennel's choice within that.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamCutoff {
    /// Unit up of the vehicle, the normal of its horizontal (same frame as
    /// the light's position).
    pub up: Vec3,
    /// Sine of the elevation beneath which the beam is full.
    pub sin_full: f32,
    /// Sine of the elevation of the cut-off, from which it is
    /// `above_fraction`.
    pub sin_cut: f32,
    /// 1 / (sin_cut - sin_full).
    pub inverse_span: f32,
    pub above_fraction: f32,
}

impl BeamCutoff {
    /// Full beneath `full_elevation_rad`, `above_fraction` from
    /// `cut_elevation_rad` up (elevations above the vehicle's horizontal;
    /// `full_elevation_rad` < `cut_elevation_rad`).
    pub fn new(
        up: Vec3,
        full_elevation_rad: f32,
        cut_elevation_rad: f32,
        above_fraction: f32,
    ) -> BeamCutoff {
        debug_assert!(full_elevation_rad < cut_elevation_rad);
        let (sin_full, sin_cut) = (full_elevation_rad.sin(), cut_elevation_rad.sin());
        BeamCutoff {
            up: up.normalize(),
            sin_full,
            sin_cut,
            inverse_span: 1.0 / (sin_cut - sin_full),
            above_fraction,
        }
    }

    /// The relative intensity at `s`, the sine of the elevation of the
    /// direction from the light (`dir_from_light . up`).
    #[inline]
    pub fn factor(&self, s: f32) -> f32 {
        if s <= self.sin_full {
            return 1.0;
        }
        let x = ((s - self.sin_full) * self.inverse_span).min(1.0);
        1.0 - (1.0 - self.above_fraction) * (x * x * (3.0 - 2.0 * x))
    }
}

impl Spot {
    /// 1 / (cos_full - cos_cutoff), the falloff's scale, for callers that
    /// evaluate one beam many times.
    pub fn inverse_span(&self) -> f32 {
        1.0 / (self.cos_full - self.cos_cutoff)
    }

    /// The beam's relative intensity at cosine `c` off its axis: 0 outside
    /// the cut-off, 1 within `cos_full`, a smoothstep between
    /// (`inverse_span` from [`Spot::inverse_span`]).
    #[inline]
    pub fn falloff(&self, c: f32, inverse_span: f32) -> f32 {
        if c <= self.cos_cutoff {
            return 0.0;
        }
        let x = ((c - self.cos_cutoff) * inverse_span).min(1.0);
        x * x * (3.0 - 2.0 * x)
    }

    /// The beam's relative intensity towards the unit direction
    /// `dir_from_light`: [`Spot::falloff`] times the cut-off's
    /// [`BeamCutoff::factor`] (`inverse_span` from [`Spot::inverse_span`]).
    #[inline]
    pub fn relative_intensity(&self, dir_from_light: Vec3, inverse_span: f32) -> f32 {
        let f = self.falloff(dir_from_light.dot(self.axis), inverse_span);
        match self.horizon {
            Some(h) if f > 0.0 => f * h.factor(dir_from_light.dot(h.up)),
            _ => f,
        }
    }
}

impl PointLight {
    /// A light shining alike in every direction.
    pub fn omni(position_m: Vec3, intensity_rgb: Vec3) -> PointLight {
        PointLight {
            position_m,
            intensity_rgb,
            spot: None,
        }
    }

    /// Radiant intensity towards the unit direction `dir_from_light`.
    #[inline]
    pub fn intensity_towards(&self, dir_from_light: Vec3) -> Vec3 {
        let Some(s) = self.spot else {
            return self.intensity_rgb;
        };
        self.intensity_rgb * s.relative_intensity(dir_from_light, s.inverse_span())
    }

    /// The light moved into another frame (`to_from_light` maps its frame
    /// into the new one; a rigid map, which turns the beam's axis and up as
    /// it turns directions).
    pub fn transformed(&self, to_from_light: &glam::Affine3A) -> PointLight {
        PointLight {
            position_m: to_from_light.transform_point3(self.position_m),
            intensity_rgb: self.intensity_rgb,
            spot: self.spot.map(|s| Spot {
                axis: to_from_light.transform_vector3(s.axis).normalize(),
                horizon: s.horizon.map(|h| BeamCutoff {
                    up: to_from_light.transform_vector3(h.up).normalize(),
                    ..h
                }),
                ..s
            }),
        }
    }
}

/// The light sources of a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneLighting {
    pub lighting: Lighting,
    /// Unit vector from the scene towards the sun (world frame).
    pub sun_direction: Vec3,
    /// Sun irradiance on a surface facing it, linear RGB (0 at night).
    pub sun_irradiance_rgb: Vec3,
    /// Diffuse sky irradiance, linear RGB.
    pub sky_irradiance_rgb: Vec3,
    /// Sky colour seen directly (zenith), linear RGB.
    pub sky_radiance_rgb: Vec3,
    /// LWIR brightness temperature of the clear sky at the zenith (C);
    /// RIG.md: -20..+10 C. Lower down the sky warms towards the air's
    /// temperature (`kennel_render::thermal_sky`).
    pub sky_temperature_c: f32,
    /// Air temperature (C).
    pub air_temperature_c: f32,
    /// Street lamps and other point lights.
    pub lamps: Vec<PointLight>,
}

impl SceneLighting {
    /// Default sun and sky for a lighting condition; lamps are added by the layout.
    pub fn new(lighting: Lighting, sun_azimuth_rad: f32) -> Self {
        match lighting {
            Lighting::Day => {
                let elev = 50f32.to_radians();
                SceneLighting {
                    lighting,
                    sun_direction: Vec3::new(
                        elev.cos() * sun_azimuth_rad.cos(),
                        elev.cos() * sun_azimuth_rad.sin(),
                        elev.sin(),
                    ),
                    sun_irradiance_rgb: Vec3::new(1.0, 0.96, 0.88),
                    sky_irradiance_rgb: Vec3::new(0.22, 0.26, 0.33),
                    sky_radiance_rgb: Vec3::new(0.45, 0.62, 0.95),
                    sky_temperature_c: -5.0,
                    air_temperature_c: 28.0,
                    lamps: Vec::new(),
                }
            }
            Lighting::Night => SceneLighting {
                lighting,
                sun_direction: Vec3::new(0.0, 0.0, -1.0),
                sun_irradiance_rgb: Vec3::ZERO,
                sky_irradiance_rgb: Vec3::new(0.010, 0.011, 0.016),
                sky_radiance_rgb: Vec3::new(0.012, 0.014, 0.03),
                sky_temperature_c: -15.0,
                air_temperature_c: 22.0,
                lamps: Vec::new(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn low_beam() -> PointLight {
        let down = 3f32.to_radians();
        PointLight {
            position_m: Vec3::new(2.0, 0.6, 0.75),
            intensity_rgb: Vec3::splat(8.0),
            spot: Some(Spot {
                axis: Vec3::new(down.cos(), 0.0, -down.sin()),
                cos_full: 20f32.to_radians().cos(),
                cos_cutoff: 40f32.to_radians().cos(),
                horizon: Some(BeamCutoff::new(
                    Vec3::Z,
                    (-1.5f32).to_radians(),
                    (-0.5f32).to_radians(),
                    0.25,
                )),
            }),
        }
    }

    /// The unit direction `elevation_deg` above the horizontal, straight ahead.
    fn ahead(elevation_deg: f32) -> Vec3 {
        let e = elevation_deg.to_radians();
        Vec3::new(e.cos(), 0.0, e.sin())
    }

    #[test]
    fn a_low_beam_is_full_beneath_its_cut_off_and_dimmed_above() {
        let l = low_beam();
        // within the round beam's full cone: the cut-off alone decides
        assert_eq!(l.intensity_towards(ahead(-1.6)), Vec3::splat(8.0));
        assert_eq!(l.intensity_towards(ahead(-10.0)), Vec3::splat(8.0));
        assert_eq!(l.intensity_towards(ahead(-0.5)), Vec3::splat(2.0));
        assert_eq!(l.intensity_towards(ahead(5.0)), Vec3::splat(2.0));
        // half way up the soft band: the smoothstep's middle, 1 - 0.75 / 2
        let mid = l.intensity_towards(ahead(-1.0)).x / 8.0;
        assert!((mid - 0.625).abs() < 2e-3, "{mid}");
        // monotone through the band
        let band: Vec<f32> = (0..=20)
            .map(|i| l.intensity_towards(ahead(-1.6 + 0.06 * i as f32)).x)
            .collect();
        assert!(band.windows(2).all(|w| w[1] <= w[0]), "{band:?}");
        // outside the round beam the cut-off adds nothing
        assert_eq!(l.intensity_towards(ahead(-45.0)), Vec3::ZERO);
        assert_eq!(l.intensity_towards(-ahead(0.0)), Vec3::ZERO);
    }

    #[test]
    fn a_low_beam_keeps_its_cut_off_when_the_vehicle_pitches() {
        // the car nose-down by 4 degrees on a slope: its horizontal turns
        // with it, so the cut-off is 4 degrees lower in the world
        let pitch = glam::Affine3A::from_rotation_y(4f32.to_radians());
        let l = low_beam().transformed(&pitch);
        let h = l.spot.unwrap().horizon.unwrap();
        assert!((h.up - pitch.transform_vector3(Vec3::Z)).length() < 1e-6);
        assert!((l.intensity_towards(ahead(-5.7)).x - 8.0).abs() < 1e-5);
        assert!((l.intensity_towards(ahead(-4.4)).x - 2.0).abs() < 1e-5);
        // a round beam stays round
        let mut round = low_beam();
        round.spot.as_mut().unwrap().horizon = None;
        assert_eq!(round.transformed(&pitch).spot.unwrap().horizon, None);
        assert_eq!(round.intensity_towards(ahead(5.0)), Vec3::splat(8.0));
    }
}
