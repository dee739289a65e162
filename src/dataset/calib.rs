//! Calibration files in the real rig's text layouts (OCamCalib, intrinsic /
//! distortion, extrinsic in millimetres) and calib.json in metres.

use glam::{DMat3, DVec3};
use kennel_render::ocam::OcamModel;
use kennel_render::pinhole::PinholeModel;
use kennel_render::rig::{Extrinsic, Rig};
use serde_json::json;

/// The forward polynomial `ss` (OCamCalib cam2world: z = ss(rho), ss[1] = 0) fitted
/// by least squares to the refined `invpol`, so the file's two polynomials agree
/// (RIG.md: the published `ss` was not refined and must not be paired with `invpol`).
pub fn fit_ss(m: &OcamModel) -> [f64; 5] {
    // unknowns a0, a2, a3, a4 over rho scaled by 1/1000 for conditioning
    let mut ata = [[0.0f64; 4]; 4];
    let mut atb = [0.0f64; 4];
    for i in 0..=200 {
        let theta = (-45.0 + 55.0 * i as f64 / 200.0).to_radians();
        let rho = m.rho(theta);
        let z = rho * theta.tan();
        let u = rho / 1000.0;
        let row = [1.0, u * u, u * u * u, u * u * u * u];
        for a in 0..4 {
            atb[a] += row[a] * z;
            for b in 0..4 {
                ata[a][b] += row[a] * row[b];
            }
        }
    }
    let x = solve4(ata, atb);
    [x[0], 0.0, x[1] / 1e6, x[2] / 1e9, x[3] / 1e12]
}

fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> [f64; 4] {
    for c in 0..4 {
        let p = (c..4).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs())).unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..4 {
            let f = a[r][c] / a[c][c];
            for k in c..4 {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        x[r] = (b[r] - (r + 1..4).map(|k| a[r][k] * x[k]).sum::<f64>()) / a[r][r];
    }
    x
}

fn fmt_list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.15e}")).collect::<Vec<_>>().join(" ")
}

/// pal_ocam.txt in the OCamCalib layout (invpol highest order first, as the rig's files).
pub fn pal_ocam_txt(m: &OcamModel) -> String {
    let ss = fit_ss(m);
    format!(
        "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world\n\
         #(kennel: fitted to the refined invpol below)\n\n{} {}\n\n\
         #polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam\n\
         #(highest order first)\n\n{} {}\n\n\
         #center: \"row\" and \"column\", starting from 0 (C convention)\n\n{:.15} {:.15}\n\n\
         #affine parameters \"c\", \"d\", \"e\"\n\n{:.15} {:.15} {:.15}\n\n\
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
        p.dist.iter().map(|d| format!("{d:.8}")).collect::<Vec<_>>().join(" ")
    )
}

/// "extrinsic" then the 4x4 camera_from_lidar, translation in millimetres.
pub fn extrinsic_txt(e: &Extrinsic) -> String {
    let r = e.rotation;
    let t = e.translation_m * 1000.0;
    let mut s = String::from("extrinsic\n");
    for i in 0..3 {
        let row = r.row(i);
        s.push_str(&format!("{:.9} {:.9} {:.9} {:.6}\n", row.x, row.y, row.z, t[i]));
    }
    s.push_str("0 0 0 1\n");
    s
}

fn mat_rows(m: DMat3) -> [[f64; 3]; 3] {
    [m.row(0).to_array(), m.row(1).to_array(), m.row(2).to_array()]
}

fn pinhole_json(p: &PinholeModel) -> serde_json::Value {
    json!({"width": p.width, "height": p.height, "intrinsic": [[p.fx, 0.0, p.cx], [0.0, p.fy, p.cy], [0.0, 0.0, 1.0]], "distortion": p.dist})
}

fn extrinsic_json(e: &Extrinsic) -> serde_json::Value {
    let lidar_from_cam_r = e.rotation.inverse();
    let c: DVec3 = e.center_in_lidar_m();
    json!({"camera_from_lidar_rotation": mat_rows(e.rotation), "camera_from_lidar_translation_m": e.translation_m.to_array(),
           "sensor2lidar_rotation": mat_rows(lidar_from_cam_r), "sensor2lidar_translation_m": c.to_array()})
}

/// calib.json: every calibration in one file, metres.
pub fn calib_json(ocam: &OcamModel, thermal: &PinholeModel, polar: &PinholeModel, rig: &Rig) -> serde_json::Value {
    let b = rig.base_from_lidar;
    json!({
        "units": "metres, radians",
        "pal": {"model": "ocamcalib", "width": ocam.width, "height": ocam.height, "invpol_highest_first": ocam.invpol,
                "ss": fit_ss(ocam), "center_row": ocam.center_row, "center_col": ocam.center_col,
                "affine_cde": [ocam.c, ocam.d, ocam.e], "extrinsic": extrinsic_json(&rig.pal)},
        "thermal": {"model": "opencv_pinhole", "camera": pinhole_json(thermal), "extrinsic": extrinsic_json(&rig.thermal)},
        "polar": {"model": "opencv_pinhole", "camera": pinhole_json(polar), "extrinsic": extrinsic_json(&rig.polar)},
        "base_from_lidar": {"matrix3": mat_rows(glam::Mat3::from(b.matrix3).as_dmat3()), "translation_m": glam::Vec3::from(b.translation).as_dvec3().to_array()},
        "camera_latency_s": rig.camera_latency_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_ss_agrees_with_invpol() {
        let m = OcamModel::pal(1);
        let ss = fit_ss(&m);
        for deg in [-40.0f64, -20.0, 0.0, 8.0] {
            let t = deg.to_radians();
            let rho = m.rho(t);
            let z: f64 = ss.iter().enumerate().map(|(i, a)| a * rho.powi(i as i32)).sum();
            let back = z.atan2(rho).to_degrees();
            assert!((back - deg).abs() < 0.2, "{deg} -> {back}");
        }
        let txt = pal_ocam_txt(&m);
        assert!(txt.contains("\n14 3.950050306613264e2 "), "{txt}");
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
