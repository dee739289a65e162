//! Calibration files in the real rig's text layouts (OCamCalib, intrinsic /
//! distortion, extrinsic in millimetres) and calib.json in metres.

use glam::{DMat3, DVec3};
use kennel_render::ocam::OcamModel;
use kennel_render::pinhole::PinholeModel;
use kennel_render::rig::{Extrinsic, Rig};
use serde_json::json;

/// Powers of rho in the fitted forward polynomial (OCamCalib keeps ss[1] = 0).
const SS_POWERS: [i32; 12] = [0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];

/// The forward polynomial `ss` (OCamCalib cam2world: z = ss(rho), ss[1] = 0) fitted
/// by least squares to the refined `invpol` over the valid band, so the file's two
/// polynomials agree (RIG.md: the published `ss` was not refined and must not be
/// paired with the refined `invpol`).
pub fn fit_ss(m: &OcamModel) -> Vec<f64> {
    let mut rows = Vec::new();
    let mut rhs = Vec::new();
    for i in 0..=400 {
        let theta = (-45.0 + 55.0 * i as f64 / 400.0).to_radians();
        let rho = m.rho(theta);
        let z = rho * theta.tan();
        // rho scaled by 1/1000 for conditioning; weights 1/|(rho, z)| make the residual an angle
        let w = 1.0 / (rho * rho + z * z).sqrt();
        rows.push(
            SS_POWERS
                .iter()
                .map(|&p| (rho / 1000.0).powi(p) * w)
                .collect::<Vec<f64>>(),
        );
        rhs.push(z * w);
    }
    let x = least_squares(rows, rhs);
    let mut ss = vec![0.0; 13];
    for (k, &p) in SS_POWERS.iter().enumerate() {
        ss[p as usize] = x[k] / 1000f64.powi(p);
    }
    ss
}

/// Least squares by Householder QR (the normal equations are too ill-conditioned here).
fn least_squares(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let (m, n) = (a.len(), a[0].len());
    for c in 0..n {
        let norm = (c..m).map(|r| a[r][c] * a[r][c]).sum::<f64>().sqrt();
        let alpha = if a[c][c] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (c..m).map(|r| a[r][c]).collect();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        if vv == 0.0 {
            continue;
        }
        for k in c..n {
            let dot: f64 = (c..m).map(|r| v[r - c] * a[r][k]).sum::<f64>() * 2.0 / vv;
            for r in c..m {
                a[r][k] -= dot * v[r - c];
            }
        }
        let dot: f64 = (c..m).map(|r| v[r - c] * b[r]).sum::<f64>() * 2.0 / vv;
        for r in c..m {
            b[r] -= dot * v[r - c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        x[r] = (b[r] - (r + 1..n).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    x
}

/// `x` in the exponent form of C's `%e` (`3.950050306613264e+02`), as
/// OCamCalib's files print their coefficients, with the shortest mantissa
/// that reads back to the same f64 (Rust's `{:e}` alone would write `e2`).
fn c_exponent(x: f64) -> String {
    let s = format!("{x:e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let e: i32 = exp.parse().unwrap_or(0);
            let sign = if e < 0 { '-' } else { '+' };
            format!("{mantissa}e{sign}{:02}", e.abs())
        }
        None => s, // NaN or inf
    }
}

fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|&x| c_exponent(x))
        .collect::<Vec<_>>()
        .join(" ")
}

/// pal_ocam.txt in the OCamCalib layout (invpol highest order first, as the
/// rig's files): each section one comment line, a blank line, then its
/// numbers, so OCamCalib's own C reader (`get_ocam_model`, which skips one
/// line per section) reads it; kennel's notes sit at the end of those lines.
pub fn pal_ocam_txt(m: &OcamModel) -> String {
    let ss = fit_ss(m);
    format!(
        "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world \
         [kennel: fitted to the refined invpol below; evaluate in float64 as written]\n\n{} {}\n\n\
         #polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam \
         [highest order first, as the rig's files]\n\n{} {}\n\n\
         #center: \"row\" and \"column\", starting from 0 (C convention)\n\n{} {}\n\n\
         #affine parameters \"c\", \"d\", \"e\"\n\n{} {} {}\n\n\
         #image size: \"height\" and \"width\"\n\n{} {}\n",
        ss.len(),
        fmt_list(&ss),
        m.invpol.len(),
        fmt_list(&m.invpol),
        m.center_row,
        m.center_col,
        m.c,
        m.d,
        m.e,
        m.height,
        m.width
    )
}

/// "intrinsic" 3x3 then "distortion" k1 k2 p1 p2 k3.
pub fn intrinsic_txt(p: &PinholeModel) -> String {
    format!(
        "intrinsic\n{:.6} 0 {:.6}\n0 {:.6} {:.6}\n0 0 1\ndistortion\n{}\n",
        p.fx,
        p.cx,
        p.fy,
        p.cy,
        p.dist
            .iter()
            .map(|d| format!("{d:.8}"))
            .collect::<Vec<_>>()
            .join(" ")
    )
}

/// "extrinsic" then the 4x4 camera_from_lidar, translation in millimetres.
pub fn extrinsic_txt(e: &Extrinsic) -> String {
    let r = e.rotation;
    let t = e.translation_m * 1000.0;
    let mut s = String::from("extrinsic\n");
    for i in 0..3 {
        let row = r.row(i);
        s.push_str(&format!(
            "{:.9} {:.9} {:.9} {:.6}\n",
            row.x, row.y, row.z, t[i]
        ));
    }
    s.push_str("0 0 0 1\n");
    s
}

fn mat_rows(m: DMat3) -> [[f64; 3]; 3] {
    [
        m.row(0).to_array(),
        m.row(1).to_array(),
        m.row(2).to_array(),
    ]
}

fn pinhole_json(p: &PinholeModel) -> serde_json::Value {
    json!({"width": p.width, "height": p.height, "intrinsic": [[p.fx, 0.0, p.cx], [0.0, p.fy, p.cy], [0.0, 0.0, 1.0]], "distortion": p.dist})
}

fn extrinsic_json(e: &Extrinsic) -> serde_json::Value {
    let lidar_from_cam_r = e.rotation.inverse();
    let c: DVec3 = e.center_in_lidar_m();
    let r = mat_rows(e.rotation);
    let t = e.translation_m.to_array();
    // the same transform as one 4x4 row-major matrix (FORMAT.md: "or 4x4
    // row-major where a file says so"); the PAL's has the calibration's
    // reflection (det -1), which no quaternion can hold
    let m4: Vec<[f64; 4]> = (0..3)
        .map(|i| [r[i][0], r[i][1], r[i][2], t[i]])
        .chain(std::iter::once([0.0, 0.0, 0.0, 1.0]))
        .collect();
    json!({"camera_from_lidar_rotation": r, "camera_from_lidar_translation_m": t,
           "camera_from_lidar_4x4_row_major_m": m4,
           "sensor2lidar_rotation": mat_rows(lidar_from_cam_r), "sensor2lidar_translation_m": c.to_array()})
}

/// Every file of a sequence's calib/ (name, contents), as written.
pub fn calib_files(
    ocam: &OcamModel,
    thermal: &PinholeModel,
    polar: &PinholeModel,
    rig: &Rig,
) -> Vec<(&'static str, String)> {
    let json = serde_json::to_string_pretty(&calib_json(ocam, thermal, polar, rig))
        .expect("calib.json serializes");
    vec![
        ("pal_ocam.txt", pal_ocam_txt(ocam)),
        ("thermal_intrinsic.txt", intrinsic_txt(thermal)),
        ("polar_intrinsic.txt", intrinsic_txt(polar)),
        ("extrinsic_pal.txt", extrinsic_txt(&rig.pal)),
        ("extrinsic_thermal.txt", extrinsic_txt(&rig.thermal)),
        ("extrinsic_polar.txt", extrinsic_txt(&rig.polar)),
        ("calib.json", json),
    ]
}

/// calib.json: every calibration in one file, metres; the rig's f32 numbers
/// as their shortest decimals (0.02, not 0.019999999552965164:
/// [`super::json_numbers`]).
pub fn calib_json(
    ocam: &OcamModel,
    thermal: &PinholeModel,
    polar: &PinholeModel,
    rig: &Rig,
) -> serde_json::Value {
    let b = rig.base_from_lidar;
    let q = glam::Quat::from_mat3(&glam::Mat3::from(b.matrix3));
    let base_q = [q.w, q.x, q.y, q.z];
    let mut v = json!({
        "units": "metres, radians",
        "pal": {"model": "ocamcalib", "width": ocam.width, "height": ocam.height, "invpol_highest_first": ocam.invpol,
                "ss": fit_ss(ocam), "center_row": ocam.center_row, "center_col": ocam.center_col,
                "affine_cde": [ocam.c, ocam.d, ocam.e], "extrinsic": extrinsic_json(&rig.pal)},
        "thermal": {"model": "opencv_pinhole", "camera": pinhole_json(thermal), "extrinsic": extrinsic_json(&rig.thermal)},
        "polar": {"model": "opencv_pinhole", "camera": pinhole_json(polar), "extrinsic": extrinsic_json(&rig.polar)},
        "base_from_lidar": {"matrix3": mat_rows(glam::Mat3::from(b.matrix3).as_dmat3()), "translation_m": glam::Vec3::from(b.translation).as_dvec3().to_array(), "rotation_wxyz": base_q},
        "camera_latency_s": rig.camera_latency_s,
    });
    super::json_numbers::tidy_f32(&mut v);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calib_json_writes_the_rigs_f32_numbers_short() {
        let rig = Rig::panommocc(0.0, 0.0);
        let (t, p) = (PinholeModel::thermal(1), PinholeModel::polar(1));
        let v = calib_json(&OcamModel::pal(1), &t, &p, &rig);
        // the LiDAR 2 cm ahead of the base's centre (an f32 in the rig)
        let x = &v["base_from_lidar"]["translation_m"][0];
        assert_eq!(x.to_string(), "0.02");
        assert_eq!(
            x.as_f64().unwrap() as f32,
            rig.base_from_lidar.translation.x
        );
        let text = serde_json::to_string_pretty(&v).unwrap();
        assert!(!text.contains("0.0199999"), "{text}");
    }

    #[test]
    fn fitted_ss_agrees_with_invpol() {
        let m = OcamModel::pal(1);
        let ss = fit_ss(&m);
        let mut worst_inner = 0.0f64;
        let mut worst_edge = 0.0f64;
        for tenth in -450..=100 {
            let deg = tenth as f64 / 10.0;
            let rho = m.rho(deg.to_radians());
            let z: f64 = ss
                .iter()
                .enumerate()
                .map(|(i, a)| a * rho.powi(i as i32))
                .sum();
            let err = (z.atan2(rho).to_degrees() - deg).abs();
            if deg >= -40.0 {
                worst_inner = worst_inner.max(err);
            } else {
                worst_edge = worst_edge.max(err);
            }
        }
        // the refined invpol is not a smooth inverse of any short polynomial: 0.1 deg is what
        // a degree-12 fit reaches (kennel itself inverts invpol numerically)
        assert!(
            worst_inner.max(worst_edge) < 0.12,
            "fit error: {worst_inner} / {worst_edge} deg"
        );
        let txt = pal_ocam_txt(&m);
        assert!(txt.contains("\n14 3.950050306613264e+02 "), "{txt}");
        assert!(txt.contains("2048 2448"));
    }

    #[test]
    fn extrinsic_is_in_millimetres() {
        let rig = Rig::panommocc(0.0, 0.0);
        let t = extrinsic_txt(&rig.pal);
        let first = t.lines().nth(1).unwrap();
        assert!(first.ends_with("-7.100000"), "{first}");
    }
}
