//! The per-sequence CSV tables: poses.csv, imu.csv, jitter.csv (FORMAT.md) and
//! trace.csv (kennel's full-rate body trace, docs/FORMAT.md).

use glam::{Quat, Vec3};
use kennel_sim::imu::ImuSample;
use kennel_sim::PoseSample;
use std::fmt::Write;

/// One row of poses.csv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseRow {
    pub frame: u32,
    pub t_s: f64,
    /// world_from_lidar at the frame time.
    pub translation_m: Vec3,
    pub rotation: Quat,
    /// Attitude of the base (ZYX Euler).
    pub roll_deg: f32,
    pub pitch_deg: f32,
    pub yaw_deg: f32,
    pub base_height_m: f32,
}

/// One row of jitter.csv.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JitterRow {
    pub frame: u32,
    pub d_roll_deg: f32,
    pub d_pitch_deg: f32,
    pub d_heave_m: f32,
    /// The strip's shift at its centre column and its fit over the horizon
    /// (rows; `crate::pipeline::poses::RowShift`).
    pub pal_erp_row_shift_px: f32,
    pub pal_erp_row_shift_mean_px: f32,
    pub pal_erp_row_shift_cos_px: f32,
    pub pal_erp_row_shift_sin_px: f32,
}

/// Appends ",tx,ty,tz,qw,qx,qy,qz" (m to 1 um, quaternion to 1e-9).
fn write_pose(s: &mut String, t: Vec3, q: Quat) {
    // the physics' body rotations drift off unit length by some 1e-5: a
    // table of orientations holds unit quaternions
    let q = q.normalize();
    let _ = write!(
        s,
        ",{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9}",
        t.x, t.y, t.z, q.w, q.x, q.y, q.z
    );
}

/// poses.csv text.
pub fn poses_csv(rows: &[PoseRow]) -> String {
    let mut s = format!("{POSES_HEADER}\n");
    for r in rows {
        let _ = write!(s, "{},{:.6}", r.frame, r.t_s);
        write_pose(&mut s, r.translation_m, r.rotation);
        let _ = writeln!(
            s,
            ",{:.6},{:.6},{:.6},{:.6}",
            r.roll_deg, r.pitch_deg, r.yaw_deg, r.base_height_m
        );
    }
    s
}

/// Where imu.csv and trace.csv begin (s): one LiDAR sweep (100 ms) before
/// frame 0, whose points were measured from then on (their dt down to
/// -0.1 s), so that frame 0 can be motion-corrected like the others.
pub const TABLES_START_S: f64 = -0.1;

/// A table row's time: from [`TABLES_START_S`] on (to within rounding).
fn in_tables(t_s: f64) -> bool {
    t_s >= TABLES_START_S - 1e-9
}

/// A time as written: -0.000000 written 0.000000.
fn table_time(t_s: f64) -> f64 {
    if t_s.abs() < 1e-9 {
        0.0
    } else {
        t_s
    }
}

/// imu.csv text (samples from [`TABLES_START_S`] on).
pub fn imu_csv(samples: &[ImuSample]) -> String {
    let mut s = format!("{IMU_HEADER}\n");
    for m in samples.iter().filter(|m| in_tables(m.t_s)) {
        let (g, a) = (m.gyro_radps, m.accel_mps2);
        let _ = writeln!(
            s,
            "{:.6},{:.6},{:.6},{:.6},{:.5},{:.5},{:.5}",
            table_time(m.t_s),
            g.x,
            g.y,
            g.z,
            a.x,
            a.y,
            a.z
        );
    }
    s
}

/// jitter.csv text.
pub fn jitter_csv(rows: &[JitterRow]) -> String {
    let mut s = format!("{JITTER_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4}",
            r.frame,
            r.d_roll_deg,
            r.d_pitch_deg,
            r.d_heave_m,
            r.pal_erp_row_shift_px,
            r.pal_erp_row_shift_mean_px,
            r.pal_erp_row_shift_cos_px,
            r.pal_erp_row_shift_sin_px
        );
    }
    s
}

/// The headers of poses.csv, imu.csv and jitter.csv (FORMAT.md).
pub const POSES_HEADER: &str =
    "frame,t_s,tx,ty,tz,qw,qx,qy,qz,roll_deg,pitch_deg,yaw_deg,base_height_m";
pub const IMU_HEADER: &str = "t_s,gyro_x,gyro_y,gyro_z,accel_x,accel_y,accel_z";
pub const JITTER_HEADER: &str = "frame,d_roll_deg,d_pitch_deg,d_heave_m,pal_erp_row_shift_px,\
pal_erp_row_shift_mean_px,pal_erp_row_shift_cos_px,pal_erp_row_shift_sin_px";

/// The header of trace.csv.
pub const TRACE_HEADER: &str = "t_s,tx,ty,tz,qw,qx,qy,qz,\
nominal_tx,nominal_ty,nominal_tz,nominal_qw,nominal_qx,nominal_qy,nominal_qz,\
d_roll_deg,d_pitch_deg,d_yaw_deg,d_heave_m,\
fr_abduction,fr_hip,fr_knee,fl_abduction,fl_hip,fl_knee,\
rr_abduction,rr_hip,rr_knee,rl_abduction,rl_hip,rl_knee,\
contact_fr,contact_fl,contact_rr,contact_rl,stand_up";

/// trace.csv text: world_from_base and its nominal twin, the jitter, the joint
/// angles (rad), the foot contacts (0/1) and the stand-up resets (0/1) at
/// the trace rate, samples from
/// [`TABLES_START_S`] on.
pub fn trace_csv(trace: &[PoseSample]) -> String {
    let mut s = String::from(TRACE_HEADER);
    s.push('\n');
    for p in trace.iter().filter(|p| in_tables(p.t_s)) {
        let j = p.jitter;
        let _ = write!(s, "{:.6}", table_time(p.t_s));
        write_pose(&mut s, p.position_m, p.rotation);
        write_pose(&mut s, p.nominal_position_m, p.nominal_rotation);
        let _ = write!(
            s,
            ",{:.6},{:.6},{:.6},{:.6}",
            j.roll_rad.to_degrees(),
            j.pitch_rad.to_degrees(),
            j.yaw_rad.to_degrees(),
            j.heave_m
        );
        for leg in &p.joints_rad {
            for a in leg {
                let _ = write!(s, ",{a:.6}");
            }
        }
        for c in p.foot_contacts {
            let _ = write!(s, ",{}", c as u8);
        }
        let _ = write!(s, ",{}", p.stand_up as u8);
        s.push('\n');
    }
    s
}

/// Parses a CSV with a header into rows of f64 (for validate and preview).
pub fn parse_csv(text: &str) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or("empty file")?
        .split(',')
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        let row: Result<Vec<f64>, _> = l.split(',').map(str::parse::<f64>).collect();
        let row = row.map_err(|e| format!("line {}: {e}", i + 2))?;
        if row.len() != header.len() {
            return Err(format!(
                "line {}: {} columns, header has {}",
                i + 2,
                row.len(),
                header.len()
            ));
        }
        rows.push(row);
    }
    Ok((header, rows))
}

/// [`parse_csv`], and every value finite: "nan" and "inf" parse as
/// floats, and no table of the contract holds them (validate's reading;
/// the readers take a table as it is and use the columns they need).
pub fn parse_finite_csv(text: &str) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let (header, rows) = parse_csv(text)?;
    for (i, row) in rows.iter().enumerate() {
        if let Some(c) = row.iter().position(|v| !v.is_finite()) {
            return Err(format!("line {}: {} is {}", i + 2, header[c], row[c]));
        }
    }
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_parse_and_non_finite_or_ragged_rows_are_named() {
        let (h, rows) = parse_finite_csv("t_s,a\n0.0,1.5\n0.005,-2\n").unwrap();
        assert_eq!(
            (h, rows),
            (
                vec!["t_s".into(), "a".into()],
                vec![vec![0.0, 1.5], vec![0.005, -2.0]]
            )
        );
        let nan = "t_s,a\n0,1\n0.005,nan\n";
        assert_eq!(parse_finite_csv(nan), Err("line 3: a is NaN".into()));
        // a reader takes it (and uses the columns it needs)
        assert!(parse_csv(nan).unwrap().1[1][1].is_nan());
        assert_eq!(
            parse_finite_csv("t_s,a\ninf,1\n"),
            Err("line 2: t_s is inf".into())
        );
        assert_eq!(
            parse_finite_csv("t_s,a\n0,1,2\n"),
            Err("line 2: 3 columns, header has 2".into())
        );
        assert!(parse_csv("t_s,a\n0,x\n")
            .unwrap_err()
            .starts_with("line 2: "));
        assert_eq!(parse_csv(""), Err("empty file".into()));
    }
}
