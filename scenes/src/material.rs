//! Surface materials: what each sensor needs to know about a surface.
//!
//! LWIR emissivities and temperatures follow RIG.md (thermal camera section);
//! refractive indices are textbook values; 905 nm reflectivities are estimates.

use serde::Serialize;

/// Index into [`MATERIALS`].
pub type MaterialId = u16;

/// Temperatures of a surface in degrees Celsius (RIG.md "typical summer temperatures").
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TemperatureModel {
    /// Surface temperature by day when facing the sun (C).
    pub day_sunlit_c: f32,
    /// Surface temperature by day in shade (C).
    pub day_shaded_c: f32,
    /// Surface temperature at night (C).
    pub night_c: f32,
}

/// One surface material.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Material {
    /// Name, e.g. `asphalt`.
    pub name: &'static str,
    /// Visible albedo, linear RGB in 0..1.
    pub albedo_rgb: [f32; 3],
    /// Relative amplitude of the procedural texture variation (0..1).
    pub texture_amplitude: f32,
    /// Microfacet roughness (0 mirror, 1 matte).
    pub roughness: f32,
    /// LWIR emissivity (8-14 um).
    pub emissivity: f32,
    /// Temperature model.
    pub temperature: TemperatureModel,
    /// Refractive index for the Fresnel polarization model.
    pub refractive_index: f32,
    /// Fraction of reflected light that is specular (0..1), the rest diffuse.
    pub specular_fraction: f32,
    /// Diffuse reflectivity at 905 nm (0..1).
    pub lidar_reflectivity: f32,
    /// Retro-reflection towards the source at normal incidence, as the
    /// reflectivity a Lambertian target would need to return as much
    /// (0 for none; retro-reflective sheeting is some hundreds).
    pub lidar_retro_gain: f32,
    /// Light emitted at night (lit windows, lamp heads), linear RGB.
    pub night_emission_rgb: [f32; 3],
}

#[allow(clippy::too_many_arguments)]
const fn mat(
    name: &'static str,
    albedo_rgb: [f32; 3],
    roughness: f32,
    emissivity: f32,
    t: [f32; 3],
    refractive_index: f32,
    specular_fraction: f32,
    lidar_reflectivity: f32,
) -> Material {
    Material {
        name,
        albedo_rgb,
        texture_amplitude: 0.15,
        roughness,
        emissivity,
        temperature: TemperatureModel {
            day_sunlit_c: t[0],
            day_shaded_c: t[1],
            night_c: t[2],
        },
        refractive_index,
        specular_fraction,
        lidar_reflectivity,
        lidar_retro_gain: 0.0,
        night_emission_rgb: [0.0; 3],
    }
}

/// Material ids, one constant per entry of [`MATERIALS`].
pub mod ids {
    use super::MaterialId;
    pub const ASPHALT: MaterialId = 0;
    pub const LANE_PAINT: MaterialId = 1;
    pub const CONCRETE: MaterialId = 2;
    pub const GRASS: MaterialId = 3;
    pub const SOIL: MaterialId = 4;
    pub const BARK: MaterialId = 5;
    pub const FOLIAGE: MaterialId = 6;
    pub const BRICK: MaterialId = 7;
    pub const PLASTER: MaterialId = 8;
    pub const GLASS: MaterialId = 9;
    pub const CAR_PAINT: MaterialId = 10;
    pub const TYRE: MaterialId = 11;
    pub const METAL_POLE: MaterialId = 12;
    pub const SKIN_CLOTH: MaterialId = 13;
    pub const WOOD: MaterialId = 14;
    pub const PLASTIC: MaterialId = 15;
    pub const ROOF_TILE: MaterialId = 16;
    pub const LIT_WINDOW: MaterialId = 17;
    pub const LAMP_HEAD: MaterialId = 18;
    pub const CAR_PAINT_RUNNING: MaterialId = 19;
    pub const HEADLIGHT: MaterialId = 20;
    pub const TAILLIGHT: MaterialId = 21;
    pub const SIGN_SHEETING: MaterialId = 22;
    pub const TAILLIGHT_UNLIT: MaterialId = 23;
    pub const HOOD_RUNNING: MaterialId = 24;
    pub const TYRE_RUNNING: MaterialId = 25;
    pub const EXHAUST_RUNNING: MaterialId = 26;
    pub const BARE_METAL: MaterialId = 27;
}

/// ASTM D4956 type III (high-intensity prismatic) white sheeting's minimum
/// coefficient of retro-reflection, 250 cd/lx/m^2 at 0.2 deg observation and
/// -4 deg entrance, as a Lambertian reflectivity: a diffuse white of
/// reflectivity rho has R_A = rho / pi, so pi x 250.
const SIGN_SHEETING_RETRO_GAIN: f32 = std::f32::consts::PI * 250.0;

/// The material table. Temperatures: [day sun-lit, day shaded, night] in C.
pub const MATERIALS: [Material; 28] = [
    mat(
        "asphalt",
        [0.08, 0.08, 0.09],
        0.9,
        0.93,
        [52.0, 34.0, 32.0],
        1.6,
        0.05,
        0.12,
    ),
    mat(
        "lane_paint",
        [0.75, 0.75, 0.72],
        0.7,
        0.94,
        [44.0, 32.0, 28.0],
        1.5,
        0.08,
        0.60,
    ),
    mat(
        "concrete",
        [0.42, 0.41, 0.39],
        0.9,
        0.93,
        [45.0, 31.0, 27.0],
        1.55,
        0.04,
        0.35,
    ),
    mat(
        "grass",
        [0.10, 0.22, 0.06],
        1.0,
        0.98,
        [35.0, 27.0, 25.0],
        1.4,
        0.02,
        0.45,
    ),
    mat(
        "soil",
        [0.24, 0.18, 0.12],
        1.0,
        0.94,
        [42.0, 29.0, 24.0],
        1.5,
        0.02,
        0.25,
    ),
    mat(
        "bark",
        [0.18, 0.12, 0.08],
        1.0,
        0.96,
        [30.0, 27.0, 22.0],
        1.5,
        0.02,
        0.20,
    ),
    mat(
        "foliage",
        [0.06, 0.16, 0.04],
        0.9,
        0.98,
        [28.0, 26.0, 21.0],
        1.4,
        0.06,
        0.50,
    ),
    mat(
        "brick",
        [0.38, 0.18, 0.12],
        0.9,
        0.93,
        [48.0, 32.0, 27.0],
        1.55,
        0.04,
        0.30,
    ),
    mat(
        "plaster",
        [0.70, 0.66, 0.58],
        0.9,
        0.93,
        [46.0, 32.0, 26.0],
        1.5,
        0.04,
        0.55,
    ),
    mat(
        "glass",
        [0.10, 0.13, 0.15],
        0.05,
        0.93,
        [38.0, 30.0, 24.0],
        1.52,
        0.90,
        0.08,
    ),
    mat(
        "car_paint",
        [0.45, 0.05, 0.05],
        0.2,
        0.92,
        [58.0, 36.0, 24.0],
        1.5,
        0.40,
        0.50,
    ),
    mat(
        "tyre",
        [0.03, 0.03, 0.03],
        0.8,
        0.95,
        [48.0, 34.0, 24.0],
        1.5,
        0.05,
        0.05,
    ),
    // painted or powder-coated steel (posts, lamp poles, bollards, fences,
    // bicycle frames, bench legs): the paint is what the cameras see, a
    // dielectric of n 1.5 with paint's LWIR emissivity (RIG.md 0.92-0.96);
    // bare metal (emissivity 0.2-0.3) would need a complex refractive index,
    // which the Fresnel model does not take (n 1.6 with 0.30 mixed the two:
    // a sunlit post read about 8 K cold)
    mat(
        "metal_pole",
        [0.50, 0.51, 0.52],
        0.4,
        0.92,
        [45.0, 32.0, 23.0],
        1.5,
        0.35,
        0.60,
    ),
    mat(
        "skin_cloth",
        [0.35, 0.28, 0.24],
        0.9,
        0.98,
        [34.0, 34.0, 33.0],
        1.4,
        0.03,
        0.40,
    ),
    mat(
        "wood",
        [0.40, 0.28, 0.16],
        0.8,
        0.94,
        [42.0, 30.0, 22.0],
        1.5,
        0.05,
        0.40,
    ),
    mat(
        "plastic",
        [0.15, 0.30, 0.15],
        0.5,
        0.94,
        [46.0, 31.0, 23.0],
        1.46,
        0.15,
        0.45,
    ),
    mat(
        "roof_tile",
        [0.30, 0.12, 0.08],
        0.8,
        0.93,
        [55.0, 33.0, 24.0],
        1.55,
        0.06,
        0.30,
    ),
    Material {
        night_emission_rgb: [1.6, 1.3, 0.8],
        ..mat(
            "lit_window",
            [0.10, 0.13, 0.15],
            0.05,
            0.93,
            [38.0, 30.0, 26.0],
            1.52,
            0.90,
            0.08,
        )
    },
    // a luminaire: glass lens in a painted housing, LWIR emissivity 0.94
    // (RIG.md: glass 0.92-0.94, paint 0.92-0.96)
    Material {
        night_emission_rgb: [6.0, 5.2, 3.8],
        ..mat(
            "lamp_head",
            [0.8, 0.8, 0.75],
            0.3,
            0.94,
            [40.0, 32.0, 45.0],
            1.5,
            0.20,
            0.50,
        )
    },
    // a car with its engine running: warm body (RIG.md: sunlit car body 45-65 C)
    mat(
        "car_paint_running",
        [0.12, 0.18, 0.45],
        0.2,
        0.92,
        [62.0, 48.0, 42.0],
        1.5,
        0.40,
        0.50,
    ),
    // polycarbonate lenses, head and tail: plastics, 0.94 (RIG.md)
    Material {
        night_emission_rgb: [5.0, 4.8, 4.2],
        ..mat(
            "headlight",
            [0.85, 0.85, 0.85],
            0.05,
            0.94,
            [45.0, 40.0, 38.0],
            1.5,
            0.80,
            0.70,
        )
    },
    // the red lens holds the rear reflex reflector (UN ECE R3); over the
    // lamp's whole face its retro-reflection is a few percent of sheeting's
    // (kennel's estimate: the reflector is about a tenth of the face)
    Material {
        night_emission_rgb: [2.5, 0.1, 0.05],
        lidar_retro_gain: 30.0,
        ..mat(
            "taillight",
            [0.5, 0.02, 0.02],
            0.1,
            0.94,
            [40.0, 36.0, 32.0],
            1.5,
            0.60,
            0.50,
        )
    },
    // a traffic sign's face: retro-reflective sheeting (EN 12899-1 requires
    // it) on an aluminium plate; acrylic film, so LWIR emissivity as plastics
    // (RIG.md: 0.94)
    Material {
        lidar_retro_gain: SIGN_SHEETING_RETRO_GAIN,
        ..mat(
            "sign_sheeting",
            [0.70, 0.70, 0.68],
            0.3,
            0.94,
            [44.0, 30.0, 20.0],
            1.49,
            0.25,
            0.60,
        )
    },
    // a parked car's tail lamp: the same lens and reflex reflector, dark
    // and at the body's temperature
    Material {
        lidar_retro_gain: 30.0,
        ..mat(
            "taillight_unlit",
            [0.5, 0.02, 0.02],
            0.1,
            0.94,
            [46.0, 31.0, 23.0],
            1.5,
            0.60,
            0.50,
        )
    },
    // A running car's hot parts (kennel's estimates; RIG.md gives only the
    // sunlit body, 45-65 C): the bonnet and grille over the engine bay,
    // warmed from below by the engine and its coolant (about 90 C), the
    // car paint's optics
    mat(
        "hood_running",
        [0.12, 0.18, 0.45],
        0.2,
        0.92,
        [75.0, 64.0, 56.0],
        1.5,
        0.40,
        0.50,
    ),
    // tyres warmed by rolling, 10 K or so above a parked car's
    mat(
        "tyre_running",
        [0.03, 0.03, 0.03],
        0.8,
        0.95,
        [56.0, 44.0, 35.0],
        1.5,
        0.05,
        0.05,
    ),
    // the tailpipe: oxidised steel, well over 100 C with the engine warm
    mat(
        "exhaust_running",
        [0.12, 0.11, 0.10],
        0.5,
        0.80,
        [130.0, 122.0, 115.0],
        2.5,
        0.30,
        0.20,
    ),
    // bare steel (a motorcycle's fork and bars): emissivity 0.28, as
    // weathered galvanised or polished steel reads in the LWIR (0.2-0.3);
    // its polarization is a dielectric's of n 1.6, since the Fresnel model
    // takes a real index (a metal's specular DoLP is lower, about 0.4 at
    // 58 deg)
    mat(
        "bare_metal",
        [0.55, 0.56, 0.57],
        0.2,
        0.28,
        [45.0, 32.0, 23.0],
        1.6,
        0.55,
        0.60,
    ),
];

/// The material of an id; panics on an id outside the table (ids come from [`ids`]).
pub fn material(id: MaterialId) -> &'static Material {
    &MATERIALS[id as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_values_are_physical() {
        for m in MATERIALS.iter() {
            assert!((0.0..=1.0).contains(&m.emissivity), "{}", m.name);
            assert!(m.refractive_index > 1.0, "{}", m.name);
            assert!((0.0..=1.0).contains(&m.lidar_reflectivity), "{}", m.name);
            assert!(m.lidar_retro_gain >= 0.0, "{}", m.name);
            assert!(
                m.albedo_rgb.iter().all(|a| (0.0..=1.0).contains(a)),
                "{}",
                m.name
            );
        }
        // RIG.md: skin 0.98, asphalt 0.93.
        assert_eq!(material(ids::SKIN_CLOTH).emissivity, 0.98);
        assert_eq!(material(ids::ASPHALT).emissivity, 0.93);
        assert_eq!(material(ids::LAMP_HEAD).name, "lamp_head");
        assert_eq!(material(ids::EXHAUST_RUNNING).name, "exhaust_running");
        // a running car's parts are warmer than its paint and a parked car's tyres
        for t in [
            |m: &Material| m.temperature.day_sunlit_c,
            |m: &Material| m.temperature.day_shaded_c,
            |m: &Material| m.temperature.night_c,
        ] {
            let paint = t(material(ids::CAR_PAINT_RUNNING));
            assert!(t(material(ids::HOOD_RUNNING)) > paint + 5.0);
            assert!(t(material(ids::EXHAUST_RUNNING)) > t(material(ids::HOOD_RUNNING)) + 30.0);
            assert!(t(material(ids::TYRE_RUNNING)) > t(material(ids::TYRE)) + 7.0);
        }
    }
}
