//! Lighting as scene data: the sun and sky by day, lamps and lit windows by night.

use crate::scene_type::Lighting;
use glam::Vec3;

/// A point light (street lamp, vehicle light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Position in the world frame (m).
    pub position_m: Vec3,
    /// Radiant intensity, linear RGB (arbitrary units, ~1 lights a surface at 1 m like the sun).
    pub intensity_rgb: Vec3,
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
    /// Brightness temperature of the clear sky in LWIR (C); RIG.md: -20..+10 C.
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
