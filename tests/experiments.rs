//! `kennel sweep jitter`, `kennel stats` and `kennel compare` end to end on tiny
//! generated datasets.

mod common;

use common::{column, csv, fails_with, json, kennel, ok, scratch, MODEL_TINY, TINY};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(cfg: &Path, out: &Path, extra: &[&std::ffi::OsStr]) -> std::process::Output {
    kennel()
        .args(["sweep", "jitter", "--scales", "0,1", "--sequences", "1"])
        .args(["--frames", "6", "--config"])
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn the_jitter_sweep_shares_the_world_and_reports_vjc_on_and_off() {
    let d = scratch("experiments", "sweep");
    let cfg = write(&d, "tiny.toml", TINY);
    let model = write(&d, "model-tiny.toml", MODEL_TINY);
    let out = d.join("sweep");
    // the datasets first (no checkpoint: only the true jitter is reported)
    ok(&sweep(&cfg, &out, &[]));
    let (d0, d1) = (out.join("data/jitter-0.00"), out.join("data/jitter-1.00"));
    let seq = "sequences/0000_campus_day";

    // same scene, route and timing: the nominal trajectory is identical, the
    // actual one differs, by the jitter only
    let (t0, t1) = (
        csv(&d0.join(seq).join("trace.csv")),
        csv(&d1.join(seq).join("trace.csv")),
    );
    for c in [
        "t_s",
        "nominal_tx",
        "nominal_ty",
        "nominal_tz",
        "nominal_qw",
        "nominal_qz",
    ] {
        assert_eq!(column(&t0, c), column(&t1, c), "{c}");
    }
    assert_ne!(column(&t0, "tz"), column(&t1, "tz"));
    let (p0, p1) = (
        csv(&d0.join(seq).join("poses.csv")),
        csv(&d1.join(seq).join("poses.csv")),
    );
    let (j0, j1) = (
        csv(&d0.join(seq).join("jitter.csv")),
        csv(&d1.join(seq).join("jitter.csv")),
    );
    for (axis, d_axis) in [("pitch_deg", "d_pitch_deg"), ("roll_deg", "d_roll_deg")] {
        let (a0, a1) = (column(&p0, axis), column(&p1, axis));
        let (e0, e1) = (column(&j0, d_axis), column(&j1, d_axis));
        for k in 0..a0.len() {
            // the pose difference between the scales is the jitter difference
            // (measured: within 2e-5 deg, the files' rounding, against up to 0.9 deg)
            let (dp, dj) = (a1[k] - a0[k], e1[k] - e0[k]);
            assert!((dp - dj).abs() < 1e-3, "{axis} frame {k}: {dp} vs {dj}");
        }
    }
    for c in ["tx", "ty", "tz"] {
        for (a, b) in column(&p0, c).iter().zip(column(&p1, c)) {
            assert!((a - b).abs() < 0.05, "{c}: {a} vs {b}");
        }
    }
    // the same static world: the scene files of both datasets are the same bytes
    let glb = |data: &Path, name: &str| {
        let f = d.join(name);
        ok(&kennel()
            .args(["scene", "export", "--dataset"])
            .arg(data)
            .args(["--sequence", "0", "--frame", "3", "-o"])
            .arg(&f)
            .output()
            .unwrap());
        std::fs::read(f).unwrap()
    };
    assert_eq!(glb(&d0, "a.glb"), glb(&d1, "b.glb"));
    // at jitter 0 a separate run gives the same LiDAR hits
    let again = d.join("again");
    ok(&kennel()
        .args([
            "generate",
            "--jitter",
            "0",
            "--sequences",
            "1",
            "--frames",
            "6",
            "--config",
        ])
        .arg(&cfg)
        .arg("--out")
        .arg(&again)
        .output()
        .unwrap());
    for k in 0..6 {
        let f = format!("{seq}/lidar/{k:06}.bin");
        assert_eq!(
            std::fs::read(d0.join(&f)).unwrap(),
            std::fs::read(again.join(&f)).unwrap(),
            "{f}"
        );
    }

    // a model, then the sweep again with it: the datasets are kept, each scale is
    // evaluated with VJC on and off
    let run = d.join("run");
    ok(&kennel()
        .arg("train")
        .arg("--data")
        .arg(&d1)
        .arg("--model-config")
        .arg(&model)
        .arg("--out")
        .arg(&run)
        .args(["--steps", "3"])
        .output()
        .unwrap());
    let lidar_before = std::fs::metadata(d1.join(seq).join("lidar/000000.bin"))
        .unwrap()
        .modified()
        .unwrap();
    ok(&sweep(
        &cfg,
        &out,
        &["--checkpoint".as_ref(), run.join("final.bpk").as_os_str()],
    ));
    let lidar_after = std::fs::metadata(d1.join(seq).join("lidar/000000.bin"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(
        lidar_before, lidar_after,
        "the sweep rewrote a complete dataset"
    );
    let report = json(&out.join("report.json"));
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        for k in ["vjc_on", "vjc_off"] {
            let m = r[k]["miou"].as_f64().unwrap();
            let g = r[k]["iou_geometry"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&m) && (0.0..=1.0).contains(&g), "{r}");
        }
        assert!(r["vjc_on"]["vjc_mae_px"].as_f64().unwrap() >= 0.0);
        // with VJC off the offsets are zero: the error is the mean |true shift|
        let s = r["jitter_scale"].as_f64().unwrap();
        let off = json(&out.join(format!("eval/jitter-{s:.2}/vjc-off/metrics.json")));
        let mae_off = off["vjc"]["mae_px"].as_f64().unwrap();
        let mean_abs = r["truth"]["row_shift_mean_abs_px"].as_f64().unwrap();
        assert!((mae_off - mean_abs).abs() < 1e-4, "{mae_off} vs {mean_abs}");
        // a trained VJC predicts offsets, so its error differs from the zero shift's
        let mae_on = r["vjc_on"]["vjc_mae_px"].as_f64().unwrap();
        assert!((mae_on - mae_off).abs() > 1e-5, "{mae_on} vs {mae_off}");
        assert_eq!(off["vjc"]["enabled"], false);
        assert_eq!(off["vjc"]["in_checkpoint"], true);
    }
    // the true motion grows with the scale
    assert!(
        rows[1]["truth"]["row_shift_rms_px"].as_f64().unwrap()
            > 3.0 * rows[0]["truth"]["row_shift_rms_px"].as_f64().unwrap()
    );
    let table = std::fs::read_to_string(out.join("report.csv")).unwrap();
    assert_eq!(table.lines().count(), 3);
    assert!(table.lines().all(|l| !l.contains(",,")), "{table}");
    let png = image::open(out.join("report.png")).unwrap();
    assert!(png.width() >= 1000 && png.height() >= 1000);

    // bad input: one line, nothing written
    let bad = d.join("bad");
    fails_with(
        &kennel()
            .args(["sweep", "jitter", "--scales", "0,9", "--out"])
            .arg(&bad)
            .output()
            .unwrap(),
        "jitter scale 9 is outside 0..4",
    );
    assert!(!bad.exists());
}
