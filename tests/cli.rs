//! End-to-end tests of the `kennel` command line and the dataset contract.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TINY: &str = include_str!("../configs/tiny.toml");

fn kennel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kennel"))
}

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("kennel runs")
}

fn generate(cfg: &Path, out: &Path, extra: &[&str]) -> Output {
    run(kennel()
        .arg("generate")
        .arg("--config")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(extra))
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "failed: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Every file under `dir` (relative path -> bytes).
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, m: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, m);
            } else {
                m.insert(
                    p.strip_prefix(root).unwrap().to_string_lossy().to_string(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

/// Waits (at most 120 s, else fails) until a running generate has journaled
/// more than `n` files.
fn wait_for_journal_lines(journal: &Path, n: usize) {
    let t0 = std::time::Instant::now();
    let lines = || {
        std::fs::read_to_string(journal)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    while lines() <= n {
        assert!(
            t0.elapsed().as_secs() < 120,
            "{} has {} lines after 120 s, waiting for {n}",
            journal.display(),
            lines()
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A successful generate that wrote no frame: its summary starts with `summary`.
fn assert_wrote_nothing(o: &Output, summary: &str) {
    ok(o);
    assert!(
        last_line(&o.stderr).starts_with(summary),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The last line of a command's output.
fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .trim_end()
        .lines()
        .last()
        .unwrap_or("")
        .to_string()
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    let ka: Vec<&String> = ta.keys().collect();
    let kb: Vec<&String> = tb.keys().collect();
    assert_eq!(ka, kb, "file lists differ");
    for (k, v) in &ta {
        assert!(v == &tb[k], "{k} differs");
    }
    assert!(
        ta.keys().all(|k| !k.contains(".kennel-tmp-")),
        "temporary files left"
    );
}

#[test]
fn generate_end_to_end_validates_and_is_deterministic() {
    let d = scratch("e2e");
    let cfg = write_config(&d, "tiny.toml", TINY);
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    let o = generate(&cfg, &a, &["--threads", "2"]);
    ok(&o);
    // a val split there (val_every = 2): no note about it
    assert!(!String::from_utf8_lossy(&o.stderr).contains("val split"));
    ok(&run(kennel().arg("validate").arg(&a)));
    ok(&generate(&cfg, &b, &["--threads", "2"]));
    ok(&generate(&cfg, &c, &["--threads", "1"]));
    assert_same_tree(&a, &b);
    assert_same_tree(&a, &c);
    // one sequence of a block of two: no val, and generate says what that means
    let o = generate(&cfg, &d.join("one"), &["--sequences", "1", "--frames", "1"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("kennel: note: none of the 1 sequences is in the val split")
            && err.contains("--split train"),
        "{err}"
    );
    // config.toml of the output reproduces the dataset byte for byte
    let e = d.join("e");
    ok(&generate(&a.join("config.toml"), &e, &[]));
    assert_same_tree(&a, &e);
    // every frame file is there
    let t = tree(&a);
    for dir in [
        "pal",
        "pal_erp",
        "thermal",
        "thermal_raw",
        "polar",
        "lidar",
        "occ",
        "occ3d",
        "gt/polar_depth",
    ] {
        let n = t
            .keys()
            .filter(|k| {
                k.starts_with("sequences/0001_urban-street_night/")
                    && k.contains(&format!("/{dir}/"))
            })
            .count();
        assert_eq!(n, 4, "{dir}");
    }
    // the operator walks 1.8 m behind the robot: LiDAR returns and pedestrian voxels there
    for seq in ["0000_campus_day", "0001_urban-street_night"] {
        let bin = std::fs::read(a.join(format!("sequences/{seq}/lidar/000002.bin"))).unwrap();
        let behind = bin
            .chunks_exact(20)
            .map(|r| {
                [0, 1, 2].map(|i| {
                    f32::from_le_bytes([r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]])
                })
            })
            .filter(|p| {
                (-2.3..-1.3).contains(&p[0])
                    && (-0.5..1.2).contains(&p[1])
                    && (-0.3..1.3).contains(&p[2])
            })
            .count();
        assert!(behind > 20, "{seq}: {behind} LiDAR points on the operator");
    }
    // the world of a frame as glTF: valid GLB with the operator's node
    let glb = d.join("frame.glb");
    ok(&run(kennel()
        .args(["scene", "export", "--dataset"])
        .arg(&a)
        .args([
            "--sequence",
            "0001_urban-street_night",
            "--frame",
            "2",
            "-o",
        ])
        .arg(&glb)));
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let names: Vec<&str> = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n["name"].as_str())
        .collect();
    assert!(
        names.contains(&"pedestrian.60000"),
        "operator missing: {} nodes",
        names.len()
    );
    assert!(names.iter().any(|n| n.starts_with("car.")) && names.contains(&"kennel_world"));
    let o = run(kennel()
        .args([
            "scene", "export", "--scene", "forest", "--seed", "2", "--time", "-1", "-o",
        ])
        .arg(d.join("bad.glb")));
    assert!(!o.status.success() && !d.join("bad.glb").exists());
    // preview writes a PNG
    let png = d.join("sheet.png");
    ok(&run(kennel()
        .arg("preview")
        .arg(&a)
        .args(["--sequence", "1", "--frame", "3", "-o"])
        .arg(&png)));
    let img = image::open(&png).unwrap();
    assert_eq!(img.width(), 2048);
}

#[test]
fn killed_run_resumes_to_the_same_bytes() {
    let d = scratch("resume");
    let text = TINY.replace("frames = 4", "frames = 16");
    let cfg = write_config(&d, "c.toml", &text);
    let (full, killed) = (d.join("full"), d.join("killed"));
    ok(&generate(&cfg, &full, &[]));
    let mut child = kennel()
        .arg("generate")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&killed)
        .args(["--threads", "1"])
        .spawn()
        .unwrap();
    // wait until some frames are journaled, then SIGKILL
    let journal = killed.join(".kennel/journal/0000_campus_day.jsonl");
    wait_for_journal_lines(&journal, 30);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !killed.join("manifest.jsonl").exists(),
        "the run was killed too late to test resume"
    );
    let o = generate(&cfg, &killed, &["--resume"]);
    ok(&o);
    let msg = String::from_utf8_lossy(&o.stderr);
    // "W frames written, C already complete": the killed run's frames kept
    let (written, complete) = frames_written_and_complete(&msg);
    assert!(
        complete >= 1 && written >= 1 && written + complete == 32,
        "{msg}"
    );
    assert_same_tree(&full, &killed);
    // one frame file damaged: exactly that frame is redone
    let victim = killed.join("sequences/0000_campus_day/thermal/000003.png");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let o = generate(&cfg, &killed, &["--resume"]);
    ok(&o);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert_eq!(frames_written_and_complete(&msg), (1, 31), "{msg}");
    assert_same_tree(&full, &killed);
    // resuming a complete dataset redoes nothing
    let o = generate(&cfg, &killed, &["--resume"]);
    assert_wrote_nothing(&o, "0 frames written, 32 already complete");
    // without a terminal, one plain line per sequence (for a job's log)
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("0001_urban-street_night: 0 frames written, 16 already complete, in "),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn three_shards_equal_one_run() {
    let d = scratch("shards");
    let text = TINY
        .replace("sequences = 2", "sequences = 3")
        .replace("frames = 4", "frames = 2");
    let cfg = write_config(&d, "c.toml", &text);
    let (one, sharded) = (d.join("one"), d.join("sharded"));
    ok(&generate(&cfg, &one, &[]));
    for s in ["0/3", "2/3"] {
        let o = generate(&cfg, &sharded, &["--shard", s]);
        ok(&o);
        assert!(String::from_utf8_lossy(&o.stderr).contains("kennel index"));
    }
    assert!(!sharded.join("manifest.jsonl").exists());
    let o = run(kennel().arg("index").arg(&sharded));
    assert!(
        !o.status.success(),
        "index of an incomplete dataset must fail"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("0001_urban-street_night"));
    // validate says first, in one line, that a sequence is unfinished
    let o = run(kennel().arg("validate").arg(&sharded));
    assert!(!o.status.success());
    let first = String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .to_string();
    assert!(
        first.starts_with("unfinished: 1 of 3 sequences lack frames")
            && first.contains("first 0001_urban-street_night"),
        "{first}"
    );
    // a shard of another kennel build may not add its frames to the unfinished OUT
    let build = sharded.join(".kennel/build");
    let ours = std::fs::read_to_string(&build).unwrap();
    std::fs::write(&build, "0123456789ab-another-build").unwrap();
    let o = generate(&cfg, &sharded, &["--shard", "1/3"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("another kennel build") && err.contains("0123456789ab"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!sharded.join("sequences/0001_urban-street_night").exists());
    std::fs::write(&build, ours).unwrap();
    ok(&generate(&cfg, &sharded, &["--shard", "1/3"]));
    // a file cut short after its shard finished: index says which and how
    let scan = sharded.join("sequences/0001_urban-street_night/lidar/000000.bin");
    let whole = std::fs::read(&scan).unwrap();
    std::fs::write(&scan, &whole[..100]).unwrap();
    let o = run(kennel().arg("index").arg(&sharded));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let why = format!(
        "0001_urban-street_night/lidar/000000.bin holds 100 bytes where \
         .kennel/journal/0001_urban-street_night.jsonl recorded {}",
        whole.len()
    );
    assert!(err.contains(&why), "{err}");
    std::fs::write(&scan, &whole).unwrap();
    ok(&run(kennel().arg("index").arg(&sharded)));
    assert_same_tree(&one, &sharded);
    // finished, it takes a resume by any build: nothing is written
    std::fs::write(&build, "0123456789ab-another-build").unwrap();
    let o = generate(&cfg, &sharded, &["--resume"]);
    assert_wrote_nothing(&o, "0 frames written");
    // but not where a frame would be redone: its bytes would be another build's
    std::fs::remove_file(sharded.join("sequences/0001_urban-street_night/lidar/000001.bin"))
        .unwrap();
    let o = generate(&cfg, &sharded, &["--resume"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("another kennel build"));
    assert!(!sharded
        .join("sequences/0001_urban-street_night/lidar/000001.bin")
        .exists());
}

/// The run's totals from its last line, "W frames written, C already complete".
fn frames_written_and_complete(stderr: &str) -> (u32, u32) {
    let line = stderr
        .lines()
        .rev()
        .find(|l| l.contains("frames written,") && !l.contains(": "))
        .unwrap_or_else(|| panic!("no totals in: {stderr}"));
    let num = |before: &str| -> u32 {
        let head = line.split(before).next().unwrap();
        head.rsplit(|c: char| !c.is_ascii_digit())
            .find(|w| !w.is_empty())
            .unwrap()
            .parse()
            .unwrap()
    };
    (num(" frames written"), num(" already complete"))
}

/// Runs a command that must fail with a one-line cause and leave no output.
fn fails_cleanly(o: &Output, needle: &str, out: &Path) {
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(needle), "'{needle}' not in: {err}");
    assert!(
        !out.exists() || tree(out).is_empty(),
        "files left under {}",
        out.display()
    );
}

#[test]
fn bad_input_fails_with_one_line_and_no_files() {
    let d = scratch("bad");
    let out = d.join("out");
    let unknown = write_config(
        &d,
        "unknown.toml",
        &TINY.replace("jitter = 1.0", "jitter = 1.0\nwobble = 3"),
    );
    fails_cleanly(&generate(&unknown, &out, &[]), "wobble", &out);
    let wrong = write_config(
        &d,
        "wrong.toml",
        &TINY.replace("frames = 4", "frames = \"four\""),
    );
    fails_cleanly(&generate(&wrong, &out, &[]), "dataset.frames", &out);
    let range = write_config(
        &d,
        "range.toml",
        &TINY.replace("gait_hz = 2.3", "gait_hz = 7.0"),
    );
    fails_cleanly(&generate(&range, &out, &[]), "robot.gait_hz", &out);
    fails_cleanly(
        &generate(&d.join("missing.toml"), &out, &[]),
        "missing.toml",
        &out,
    );
    let moon = write_config(
        &d,
        "moon.toml",
        &TINY.replace("types = [\"campus\"", "types = [\"moon\""),
    );
    fails_cleanly(&generate(&moon, &out, &[]), "scenes.types", &out);
    // the same inside a multi-line array: still named by its key
    let moon_lines = write_config(
        &d,
        "moon-lines.toml",
        &TINY.replace(
            "types = [\"campus\",",
            "types = [\n  \"campus\",\n  \"moon\",",
        ),
    );
    fails_cleanly(
        &generate(&moon_lines, &out, &[]),
        "key `scenes.types`",
        &out,
    );
    // arguments: a missing one is named, flags of the other bench refused
    for (args, needle) in [
        (&["validate"][..], "<DIR>"),
        (
            &["bench", "--model-config", "m.toml", "--config", "c.toml"][..],
            "cannot be used with",
        ),
        (&["bench", "--steps", "3"][..], "--model-config"),
        // beside the pipeline's own flags too (they were dropped silently)
        (
            &["bench", "--config", "c.toml", "--steps", "3"][..],
            "--model-config",
        ),
        (
            &["bench", "--frames", "2", "--backend", "wgpu"][..],
            "--model-config",
        ),
        (
            &["bench", "--model-config", "m.toml", "--steps", "0"][..],
            "--steps",
        ),
    ] {
        let o = run(kennel().args(args));
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.contains(needle), "'{needle}' not in: {err}");
    }
    // outside the gait's envelope: 1.5 m/s at 2.3 Hz needs a 0.33 m stride
    let fast = write_config(
        &d,
        "fast.toml",
        &TINY.replace("speed_mps = 1.0", "speed_mps = 1.5"),
    );
    fails_cleanly(&generate(&fast, &out, &[]), "raise gait_hz", &out);
    // legs too soft to carry the robot: the fall is reported with sequence and time
    let soft = write_config(
        &d,
        "soft.toml",
        &TINY.replace("joint_kp_nm_per_rad = 150.0", "joint_kp_nm_per_rad = 6.0"),
    );
    fails_cleanly(
        &generate(&soft, &out, &[]),
        "sequence 0000_campus_day",
        &out,
    );
    let err = String::from_utf8_lossy(&generate(&soft, &out, &[]).stderr).into_owned();
    assert!(err.contains("fell at t ="), "{err}");
    // into an empty OUT made beforehand: emptied again, and kept
    std::fs::create_dir_all(&out).unwrap();
    fails_cleanly(&generate(&soft, &out, &[]), "fell at t =", &out);
    assert!(out.is_dir());
    std::fs::remove_dir(&out).unwrap();
    let cfg = write_config(&d, "tiny.toml", TINY);
    for bad in ["3/2", "abc", "1/0", "1", "-1/2", "0/2/1", ""] {
        let arg = format!("--shard={bad}");
        fails_cleanly(&generate(&cfg, &out, &[arg.as_str()]), "shard", &out);
    }
    fails_cleanly(&generate(&cfg, &out, &["--scene", "moon"]), "moon", &out);
    fails_cleanly(
        &generate(&cfg, &out, &["--jitter", "9"]),
        "command line (--jitter 9): robot.jitter = 9",
        &out,
    );
    // a negative value reaches the range check rather than being read as a flag
    fails_cleanly(
        &generate(&cfg, &out, &["--jitter", "-1"]),
        "command line (--jitter -1): robot.jitter = -1",
        &out,
    );
    fails_cleanly(&generate(&cfg, &out, &["--frames", "-3"]), "--frames", &out);
    let asset = write_config(&d, "asset.toml", &TINY.replace("lighting = \"alternate\"", "lighting = \"alternate\"\n\n[[scenes.assets]]\nfile = \"no/such/bench.glb\"\ncount = 2"));
    fails_cleanly(&generate(&asset, &out, &[]), "scenes.assets[0].file", &out);
    // unwritable OUT: below a regular file
    std::fs::write(d.join("plainfile"), b"x").unwrap();
    let o = generate(&cfg, &d.join("plainfile/out"), &[]);
    fails_cleanly(&o, "plainfile", &d.join("plainfile/out"));
    // an OUT holding another dataset (other seed) is refused and left as it was
    let good = d.join("good");
    ok(&generate(&cfg, &good, &[]));
    let before = tree(&good);
    for extra in [&["--seed", "7"][..], &["--seed", "7", "--resume"][..]] {
        let o = generate(&cfg, &good, extra);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("different dataset") && err.trim_end().lines().count() == 1,
            "{err}"
        );
        // naming what differs
        assert!(
            err.contains("(its config.toml differs: dataset.seed 42 -> 7)"),
            "{err}"
        );
        // and how to go on with the one there
        let own = format!("--config {}", good.join("config.toml").display());
        assert!(err.contains(&own), "{err}");
        assert!(tree(&good) == before, "the existing dataset was modified");
    }
    // which does: its own config resumes it
    ok(&generate(&good.join("config.toml"), &good, &["--resume"]));
    assert!(tree(&good) == before, "a complete dataset was modified");
    // the same dataset again (e.g. a second shard) is accepted
    ok(&generate(&cfg, &good, &[]));
    // so is an OUT holding only kennel's state directory: what a shard finds
    // when another shard is preparing the same OUT, or one killed then
    let started = d.join("started");
    std::fs::create_dir_all(started.join(".kennel")).unwrap();
    ok(&generate(&cfg, &started, &["--shard", "1/2"]));
}

/// Breaks the contents FORMAT.md specifies in files of dataset `a` (a copy
/// of the tiny config's): the table, calibration, dataset.json and info
/// checks must each find theirs.
fn corrupt_contents(a: &Path) {
    let seq = a.join("sequences/0001_urban-street_night");
    let edit = |p: &Path, f: &dyn Fn(String) -> String| {
        let t = std::fs::read_to_string(p).unwrap();
        std::fs::write(p, f(t)).unwrap();
    };
    // a second comment line in the ss section: OCamCalib's C reader reads '#' as the count
    edit(&seq.join("calib/pal_ocam.txt"), &|t| {
        t.replacen("\n\n", "\n#another comment\n\n", 1)
    });
    // a calibration number changed
    edit(&seq.join("calib/extrinsic_thermal.txt"), &|t| {
        t.replacen("0 0 0 1", "0 0 0 1.000000001", 1)
    });
    edit(&seq.join("calib/polar_intrinsic.txt"), &|t| {
        t.replacen('.', "9.", 1)
    });
    // the jitter table's last frame dropped; the IMU's rows thinned to 100 Hz
    edit(&seq.join("jitter.csv"), &|t| {
        let lines: Vec<&str> = t.lines().collect();
        lines[..lines.len() - 1].join("\n") + "\n"
    });
    edit(&seq.join("imu.csv"), &|t| {
        t.lines()
            .enumerate()
            .filter(|(i, _)| *i == 0 || i % 2 == 1)
            .map(|(_, l)| format!("{l}\n"))
            .collect()
    });
    // trace.csv's first orientation scaled off unit length
    edit(&seq.join("trace.csv"), &|t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        let mut cols: Vec<String> = lines[1].split(',').map(str::to_string).collect();
        // all four components, whichever way the robot faces (qw is about 0
        // walking -x)
        for c in &mut cols[4..8] {
            *c = format!("{:.9}", c.parse::<f64>().unwrap() * 1.001);
        }
        lines[1] = cols.join(",");
        lines.join("\n") + "\n"
    });
    // a value no reader can use (nan parses as a float)
    edit(&a.join("sequences/0000_campus_day/imu.csv"), &|t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        let mut cols: Vec<String> = lines[2].split(',').map(str::to_string).collect();
        cols[4] = "nan".into();
        lines[2] = cols.join(",");
        lines.join("\n") + "\n"
    });
    // dataset.json without its class table
    edit(&a.join("dataset.json"), &|t| {
        let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
        v.as_object_mut().unwrap().remove("classes");
        v.to_string()
    });
    // the val infos' JSON twin: one with a float timestamp, and a frame that
    // is no keyframe added, without scene_type
    edit(&a.join("infos/kennel_infos_val.json"), &|t| {
        let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
        let infos = v["infos"].as_array_mut().unwrap();
        let mut extra = infos[1].clone();
        extra["frame_idx"] = serde_json::json!(1);
        extra.as_object_mut().unwrap().remove("scene_type");
        infos.push(extra);
        infos[1]["timestamp"] = serde_json::json!(1.7e15);
        v.to_string()
    });
    // the train infos without their last keyframe, and the first with a
    // turned label grid
    edit(&a.join("infos/kennel_infos_train.json"), &|t| {
        let mut v: serde_json::Value = serde_json::from_str(&t).unwrap();
        v["infos"].as_array_mut().unwrap().pop();
        v["infos"][0]["lidar2grid"][0][1] = serde_json::json!(0.5);
        v.to_string()
    });
}

fn assert_content_problems_found(report: &str) {
    for needle in [
        "pal_ocam.txt: ss: '#another' is not a whole number",
        "extrinsic_thermal.txt: last row",
        "polar_intrinsic.txt: differs from the calibration of the dataset's config.toml (rig, resolution) from line 2 on",
        "jitter.csv: ",
        "rows, expected one per frame",
        "imu.csv: rows 1 and 2",
        "0000_campus_day/imu.csv: line 3: accel_x is NaN",
        "trace.csv: row 0: quaternion qw..qz has norm",
        "dataset.json: key 'classes' missing",
        "kennel_infos_val.json: \"0001_urban-street_night_000002\" lacks 'scene_type'",
        "\"0001_urban-street_night_000002\" timestamp",
        "is not an integer (microseconds)",
        "kennel_infos_val.pkl: content differs from its JSON twin",
        "frame 1 of 0001_urban-street_night listed but not a keyframe (stride 2)",
        "infos: keyframe 2 of 0000_campus_day not listed",
        "kennel_infos_train.json: differs from the infos of the sequences' poses.csv",
        "lidar2grid is not the lidar grid's frame from poses.csv frame 0 (off by 0.5)",
    ] {
        assert!(report.contains(needle), "{needle} not in {report}");
    }
}

#[test]
fn validate_detects_truncation_dtype_and_hash_problems() {
    let d = scratch("validate");
    let cfg = write_config(&d, "tiny.toml", TINY);
    let a = d.join("a");
    ok(&generate(&cfg, &a, &[]));
    let seq = a.join("sequences/0000_campus_day");
    // truncated LiDAR file
    let lidar = seq.join("lidar/000001.bin");
    let data = std::fs::read(&lidar).unwrap();
    std::fs::write(&lidar, &data[..data.len() - 7]).unwrap();
    // occ with the wrong dtype (int32 instead of int64), manifest entry untouched
    let occ = seq.join("occ/000002.npy");
    let mut npy = std::fs::read(&occ).unwrap();
    let at = npy.windows(4).position(|w| w == b"<i8'").unwrap();
    npy[at + 2] = b'4';
    std::fs::write(&occ, &npy).unwrap();
    // same size, different bytes: a hash mismatch
    let pose = seq.join("poses.csv");
    let mut p = std::fs::read(&pose).unwrap();
    let last = p.len() - 2;
    p[last] = if p[last] == b'1' { b'2' } else { b'1' };
    std::fs::write(&pose, &p).unwrap();
    // another frame's labels under frame 3's name; frame 0's pose moved in poses.csv
    std::fs::copy(seq.join("occ/000000.npy"), seq.join("occ/000003.npy")).unwrap();
    let other = a.join("sequences/0001_urban-street_night/poses.csv");
    let text = std::fs::read_to_string(&other).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut cols: Vec<String> = lines[1].split(',').map(str::to_string).collect();
    cols[2] = format!("{:.6}", cols[2].parse::<f64>().unwrap() + 0.5);
    lines[1] = cols.join(",");
    std::fs::write(&other, lines.join("\n") + "\n").unwrap();
    corrupt_contents(&a);
    // a stray frame, a leftover temporary file, a manifest line for no file,
    // a deleted file and an npy header its parser draws below (several lines)
    std::fs::copy(seq.join("occ/000000.npy"), seq.join("occ/000099.npy")).unwrap();
    std::fs::write(a.join("infos/.x.pkl.kennel-tmp-1"), b"").unwrap();
    let mut manifest = std::fs::read_to_string(a.join("manifest.jsonl")).unwrap();
    manifest.push_str("{\"path\":\"sequences/9999_x/a\",\"bytes\":1,\"sha256\":\"00\"}\n");
    std::fs::write(a.join("manifest.jsonl"), manifest).unwrap();
    std::fs::remove_file(a.join("sequences/0001_urban-street_night/thermal/000002.png")).unwrap();
    let occ1 = seq.join("occ/000001.npy");
    let mut npy = std::fs::read(&occ1).unwrap();
    let at = npy.windows(5).position(|w| w == b"descr").unwrap();
    npy[at..at + 5].copy_from_slice(b"dxscr");
    std::fs::write(&occ1, &npy).unwrap();
    let o = run(kennel().arg("validate").arg(&a));
    assert_eq!(o.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o.stdout);
    assert_content_problems_found(&report);
    for want in [
        "occ/000099.npy: no file of this dataset",
        "infos/.x.pkl.kennel-tmp-1: a temporary file",
        "lists sequences/9999_x/a, which is no file of this dataset",
        "sequence 0001_urban-street_night: 1 file missing, the first sequences/0001_urban-street_night/thermal/000002.png",
        "occ/000001.npy: not an npy file",
    ] {
        assert!(report.contains(want), "'{want}' not in {report}");
    }
    // each problem is one line (the npy parser's context lines are cut), and
    // an absent file is in its sequence's line only
    assert!(
        report
            .lines()
            .all(|l| l.contains(": ") || l.ends_with("problem(s)")),
        "{report}"
    );
    assert!(!report.contains("000002.png: "), "{report}");
    assert!(
        report.contains("occ/000003.npy: occupied voxels differ from occ3d semantics"),
        "{report}"
    );
    assert!(
        report.contains("disagrees with poses.csv frame 0"),
        "{report}"
    );
    assert!(report.contains("lidar/000001.bin: size"), "{report}");
    assert!(report.contains("whole number of 5 x float32"), "{report}");
    assert!(
        report.contains("occ/000002.npy") && report.contains("'<i4'"),
        "{report}"
    );
    assert!(
        report.contains("poses.csv: sha256 does not match"),
        "{report}"
    );
    // a missing directory is a one-line error too
    let o = run(kennel().arg("validate").arg(d.join("nothing")));
    assert_eq!(o.status.code(), Some(1));
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let lines: Vec<&str> = all.lines().filter(|l| !l.ends_with("problem(s)")).collect();
    assert_eq!(lines.len(), 1, "{all}");
    assert!(
        lines[0].contains("nothing is not a kennel dataset"),
        "{all}"
    );
}

#[test]
fn help_version_and_default_config() {
    let o = run(kennel().arg("--help"));
    ok(&o);
    let h = String::from_utf8_lossy(&o.stdout);
    for cmd in [
        "generate", "validate", "preview", "bench", "index", "config",
    ] {
        assert!(h.contains(cmd), "{cmd} missing from --help");
    }
    let o = run(kennel().args(["generate", "--help"]));
    let h = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--config",
        "--out",
        "--sequences",
        "--frames",
        "--seed",
        "--scene",
        "--lighting",
        "--jitter",
        "--shard",
        "--resume",
        "--threads",
    ] {
        assert!(h.contains(flag), "{flag} missing from generate --help");
    }
    let o = run(kennel().arg("--version"));
    assert!(String::from_utf8_lossy(&o.stdout).contains(env!("CARGO_PKG_VERSION")));
    let o = run(kennel().args(["config", "default"]));
    ok(&o);
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        include_str!("../configs/default.toml")
    );
}

#[test]
fn bench_reports_every_stage_and_the_host_reference() {
    let dir = scratch("bench");
    let cfg = write_config(&dir, "tiny.toml", TINY);
    let o = run(kennel()
        .args(["bench", "--frames", "2", "--threads", "2", "--config"])
        .arg(&cfg));
    ok(&o);
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["config"]["frames"], 2);
    for stage in [
        "scene",
        "physics",
        "lidar_protocol_prepass",
        "lidar",
        "pal",
        "thermal",
        "polar",
        "camera_truth_images_and_masks",
        "occupancy_oracle_and_lidar_mask",
        "occupancy_protocol",
        "encode_write",
    ] {
        let ms = j["stages_ms"][stage].as_f64().unwrap();
        assert!(ms.is_finite() && ms >= 0.0, "{stage}: {ms}");
    }
    let fps = j["frames_per_s"].as_f64().unwrap();
    let with_setup = j["frames_per_s_with_setup"].as_f64().unwrap();
    assert!(fps > 0.0 && with_setup > 0.0 && with_setup <= fps, "{j}");
    // the ratio is a frame's wall time over the median of all ten reference
    // runs, which lies between the medians of the five before and the five after
    let (before, after) = (
        j["host_reference_ms"]["before"].as_f64().unwrap(),
        j["host_reference_ms"]["after"].as_f64().unwrap(),
    );
    assert!(before > 0.0 && after > 0.0, "{j}");
    let reference = 1e3 / fps / j["frame_ms_per_reference_ms"].as_f64().unwrap();
    let (lo, hi) = (before.min(after), before.max(after));
    assert!(
        (lo * (1.0 - 1e-9)..=hi * (1.0 + 1e-9)).contains(&reference),
        "{reference} outside {lo}..{hi}"
    );
}

#[test]
fn a_stop_signal_stops_cleanly_and_resume_completes() {
    // SIGTERM, as Slurm and Kubernetes stop a job; Ctrl-C's SIGINT takes the same handler
    let d = scratch("sigint");
    let text = TINY
        .replace("frames = 4", "frames = 40")
        .replace("sequences = 2", "sequences = 1");
    let cfg = write_config(&d, "c.toml", &text);
    let (full, stopped) = (d.join("full"), d.join("stopped"));
    ok(&generate(&cfg, &full, &[]));
    let child = kennel()
        .arg("generate")
        .arg("--config")
        .arg(&cfg)
        .arg("--out")
        .arg(&stopped)
        .args(["--threads", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let journal = stopped.join(".kennel/journal/0000_campus_day.jsonl");
    wait_for_journal_lines(&journal, 30);
    ok(&run(
        Command::new("kill").args(["-TERM", &child.id().to_string()])
    ));
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    assert!(!stopped.join("manifest.jsonl").exists());
    assert!(
        tree(&stopped).keys().all(|k| !k.contains(".kennel-tmp-")),
        "temporary files left after the stop"
    );
    ok(&generate(&cfg, &stopped, &["--resume"]));
    assert_same_tree(&full, &stopped);
}

#[test]
fn stats_report_class_fractions_and_agreement() {
    let d = scratch("stats");
    let cfg = write_config(&d, "tiny.toml", TINY);
    let a = d.join("a");
    ok(&generate(&cfg, &a, &[]));
    let o = run(kennel()
        .arg("stats")
        .arg(&a)
        .arg("--out")
        .arg(d.join("report")));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let types = v["scene_types"].as_object().unwrap();
    assert_eq!(types.keys().collect::<Vec<_>>(), ["campus", "urban-street"]);
    for (t, s) in types {
        assert_eq!(s["frames"], 4, "{t}");
        for kind in ["protocol", "oracle"] {
            let classes = s[kind]["classes"].as_object().unwrap();
            let sum: f64 = classes
                .values()
                .map(|c| c["fraction_of_occupied"].as_f64().unwrap())
                .sum();
            assert!(
                (sum - 1.0).abs() < 1e-9,
                "{t} {kind}: fractions sum to {sum}"
            );
            let voxels: u64 = classes
                .values()
                .map(|c| c["voxels"].as_u64().unwrap())
                .sum();
            assert_eq!(
                voxels + s[kind]["free_voxels"].as_u64().unwrap(),
                4 * 64 * 64 * 16,
                "{t} {kind}"
            );
        }
        let iou = s["protocol_vs_oracle_geometry_iou"].as_f64().unwrap();
        assert!(iou > 0.05 && iou < 1.0, "{t}: {iou}");
    }
    assert!(d.join("report/class_distribution.png").is_file());
}

#[test]
fn user_gltf_assets_are_placed_and_labelled() {
    use kennel_scenes::mesh::Mesh;
    let d = scratch("assets");
    let mut m = Mesh::default();
    kennel_scenes::objects::bench(&mut m, glam::Vec3::ZERO, 0.0, 1);
    let l = kennel_scenes::lighting::SceneLighting::new(kennel_scenes::Lighting::Day, 0.0);
    let one = kennel_scenes::Scene::from_mesh(
        kennel_scenes::SceneType::Campus,
        kennel_scenes::Lighting::Day,
        0,
        m,
        l,
        vec![],
        1.0,
    )
    .unwrap();
    let glb = d.join("bench.glb");
    std::fs::write(&glb, kennel_scenes::gltf_export::export_glb(&one.at(0.0))).unwrap();
    // the asset path is relative to the config file, not to the working directory
    let with = TINY.replace("lighting = \"alternate\"", "lighting = \"alternate\"\n\n[[scenes.assets]]\nfile = \"bench.glb\"\nscene_types = [\"campus\"]\ncount = 40");
    let (plain, placed) = (d.join("plain"), d.join("placed"));
    ok(&generate(
        &write_config(&d, "plain.toml", TINY),
        &plain,
        &[],
    ));
    ok(&generate(
        &write_config(&d, "with.toml", &with),
        &placed,
        &[],
    ));
    ok(&run(kennel().arg("validate").arg(&placed)));
    let saved = std::fs::read_to_string(placed.join("config.toml")).unwrap();
    assert!(
        saved.contains(&std::fs::canonicalize(&glb).unwrap().display().to_string()),
        "{saved}"
    );
    let manmade = |dir: &Path| -> u64 {
        let o = run(kennel().arg("stats").arg(dir));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["scene_types"]["campus"]["oracle"]["classes"]["manmade"]["voxels"]
            .as_u64()
            .unwrap()
    };
    assert!(
        manmade(&placed) > manmade(&plain),
        "{} vs {}",
        manmade(&placed),
        manmade(&plain)
    );
    // the other scene type is untouched
    let urban = "sequences/0001_urban-street_night/occ3d/000000.npz";
    assert_eq!(
        std::fs::read(plain.join(urban)).unwrap(),
        std::fs::read(placed.join(urban)).unwrap()
    );
}

/// Camera semantic images of `a` against `b` (1 sequence, 3 frames): the
/// fraction of equal pixels per image, each above `min`.
fn assert_camera_gt_agrees(a: &Path, b: &Path, min: f64) {
    let seq = "sequences/0000_campus_day/gt";
    for cam in ["pal_erp", "thermal", "polar"] {
        for k in 0..3 {
            let f = format!("{seq}/{cam}_semantic/{k:06}.png");
            let (x, y) = (
                image::open(a.join(&f)).unwrap().to_luma8(),
                image::open(b.join(&f)).unwrap().to_luma8(),
            );
            let same = x.pixels().zip(y.pixels()).filter(|(p, q)| p == q).count();
            let frac = same as f64 / x.pixels().len() as f64;
            eprintln!("{f}: {frac:.5}");
            assert!(frac > min, "{f}: {frac}");
        }
    }
}

#[test]
fn the_cpu_raster_default_writes_a_valid_dataset_that_matches_the_ray_caster() {
    let d = scratch("raster");
    assert!(TINY.contains(r#"renderer = "raster""#));
    let cfg = write_config(&d, "tiny.toml", TINY);
    let rc_cfg = write_config(
        &d,
        "tiny-rc.toml",
        &TINY.replace(r#"renderer = "raster""#, r#"renderer = "raycast""#),
    );
    let (a, rc) = (d.join("a"), d.join("rc"));
    ok(&generate(&cfg, &a, &["--sequences", "1", "--frames", "3"]));
    ok(&run(kennel().arg("validate").arg(&a)));
    ok(&generate(
        &rc_cfg,
        &rc,
        &["--sequences", "1", "--frames", "3"],
    ));
    // measured at 1/8 resolution: as the wgpu path (silhouettes finer than a texel)
    assert_camera_gt_agrees(&a, &rc, 0.99);
}

#[test]
fn the_wgpu_renderer_writes_a_valid_dataset_that_matches_the_ray_caster() {
    let d = scratch("wgpu");
    let wgpu_cfg = TINY.replace(r#"renderer = "raster""#, r#"renderer = "wgpu""#);
    assert_ne!(wgpu_cfg, TINY);
    let cfg = write_config(&d, "tiny-wgpu.toml", &wgpu_cfg);
    let (a, b) = (d.join("a"), d.join("b"));
    let o = generate(&cfg, &a, &["--sequences", "1", "--frames", "3"]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("renderer: wgpu on "),
        "the adapter is logged: {err}"
    );
    ok(&run(kennel().arg("validate").arg(&a)));
    // dataset.json records the adapter (the bytes depend on it), Vulkan here
    let meta = read_json(&a.join("dataset.json"));
    let adapter = &meta["renderer_adapter"];
    assert_eq!(adapter["backend"], "Vulkan", "{meta}");
    assert!(
        err.contains(adapter["name"].as_str().unwrap()),
        "{adapter} {err}"
    );
    // the same bytes again on the same machine and driver, on one thread
    // (one set of view targets per camera) as on two (a set per frame in flight)
    ok(&generate(
        &cfg,
        &b,
        &["--sequences", "1", "--frames", "3", "--threads", "1"],
    ));
    assert_same_tree(&a, &b);
    // against the ray caster: the camera ground truth agrees almost everywhere
    let cfg_rc = write_config(
        &d,
        "tiny.toml",
        &TINY.replace(r#"renderer = "raster""#, r#"renderer = "raycast""#),
    );
    let rc = d.join("raycast");
    ok(&generate(
        &cfg_rc,
        &rc,
        &["--sequences", "1", "--frames", "3"],
    ));
    assert!(read_json(&rc.join("dataset.json"))
        .get("renderer_adapter")
        .is_none());
    // measured at 1/8 resolution: 0.9959-0.9997 (silhouettes finer than a texel)
    assert_camera_gt_agrees(&a, &rc, 0.99);
    // and the CPU rasterizer: the same views, the same ids but for
    // rasterization rules at shared edges
    let cfg_raster = write_config(&d, "tiny-raster.toml", TINY);
    let r = d.join("raster");
    ok(&generate(
        &cfg_raster,
        &r,
        &["--sequences", "1", "--frames", "3"],
    ));
    assert_camera_gt_agrees(&a, &r, 0.99);
}

#[test]
fn camera_latency_moves_the_cameras_capture_and_not_the_lidar() {
    let d = scratch("latency");
    let base = write_config(&d, "base.toml", TINY);
    let late = write_config(
        &d,
        "late.toml",
        &TINY.replace("camera_latency_s = 0.0", "camera_latency_s = 0.05"),
    );
    let (a, b) = (d.join("a"), d.join("b"));
    ok(&generate(&base, &a, &[]));
    ok(&generate(&late, &b, &[]));
    let seq = "sequences/0000_campus_day";
    let file = |root: &Path, f: &str| std::fs::read(root.join(seq).join(f)).unwrap();
    // the LiDAR sweeps the frame's own 100 ms: the same points
    for k in 0..4 {
        let f = format!("lidar/{k:06}.bin");
        assert_eq!(file(&a, &f), file(&b, &f), "{f}");
    }
    // the cameras see the scene 50 ms later, from where the robot is then
    assert_ne!(
        file(&a, "thermal/000001.png"),
        file(&b, "thermal/000001.png")
    );
    // the infos: each camera's timestamp 50,000 us after the frame's, and
    // its ego2global the base's pose in trace.csv at the capture time
    let trace = String::from_utf8(file(&b, "trace.csv")).unwrap();
    let row_at = |t_s: f64| -> Vec<f64> {
        trace
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse().unwrap())
                    .collect::<Vec<f64>>()
            })
            .find(|r| (r[0] - t_s).abs() < 1e-7)
            .unwrap_or_else(|| panic!("no trace row at {t_s}"))
    };
    let mut checked = 0;
    for split in ["train", "val"] {
        let infos = read_json(&b.join(format!("infos/kennel_infos_{split}.json")));
        for info in infos["infos"].as_array().unwrap() {
            if info["scene_token"] != "0000_campus_day" {
                continue;
            }
            let t = info["frame_idx"].as_f64().unwrap() * 0.1;
            let xyz = |v: &serde_json::Value| -> Vec<f64> {
                (0..3).map(|i| v[i].as_f64().unwrap()).collect()
            };
            let lidar_time = info["timestamp"].as_i64().unwrap();
            let (at_frame, at_capture) = (row_at(t), row_at(t + 0.05));
            let near = |p: &[f64], r: &[f64]| (0..3).all(|i| (p[i] - r[1 + i]).abs() < 1e-5);
            assert!(near(&xyz(&info["ego2global_translation"]), &at_frame));
            for cam in ["PAL", "THERMAL", "POLAR"] {
                let c = &info["cams"][cam];
                assert_eq!(
                    c["timestamp"].as_i64().unwrap() - lidar_time,
                    50_000,
                    "{cam}"
                );
                let p = xyz(&c["ego2global_translation"]);
                assert!(near(&p, &at_capture), "{cam}: {p:?} vs {at_capture:?}");
                // the robot walked on in those 50 ms (about 5 cm at 1 m/s)
                assert!(!near(&p, &at_frame), "{cam}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 2, "{checked} keyframes of the sequence");
}

#[test]
fn the_makers_pattern_table_drives_the_sweep() {
    // a table of 20,000 rows (index, azimuth, zenith), a frame's worth, so
    // point i of every frame is row i (its time: dt = -0.1 + (i + 1) / 200
    // kHz): azimuth 0.018 deg a row, zenith 60 deg (elevation 30) except
    // every 7th row at 95 (-5); one sequence of 2 frames
    let d = scratch("pattern");
    let mut table = String::from("Time/s,Azimuth/deg,Zenith/deg\n");
    let rows: Vec<(f64, f64)> = (0..20_000)
        .map(|r| (r as f64 * 0.018, if r % 7 == 0 { 95.0 } else { 60.0 }))
        .collect();
    for (r, (az, zen)) in rows.iter().enumerate() {
        table.push_str(&format!("{},{az:.3},{zen}\n", r + 1));
    }
    table.push('\n');
    let pattern = d.join("mid360.csv");
    std::fs::write(&pattern, &table).unwrap();
    let text = TINY
        .replace("sequences = 2", "sequences = 1")
        .replace("frames = 4", "frames = 2")
        .replace(
            "lidar_pattern_file = \"\"",
            &format!("lidar_pattern_file = \"{}\"", pattern.display()),
        );
    assert!(
        text.contains("mid360.csv"),
        "the tiny config names no pattern file"
    );
    let cfg = write_config(&d, "c.toml", &text);
    let out = d.join("out");
    ok(&generate(&cfg, &out, &[]));
    // dataset.json records the table by content
    let dj: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    let input = &dj["inputs"][pattern.display().to_string()];
    assert_eq!(input["bytes"], table.len(), "{}", dj["inputs"]);
    let seq = dj["sequences"][0]["name"].as_str().unwrap().to_string();
    let (mut high, mut low) = (0usize, 0usize);
    for k in 0..2 {
        let bin = std::fs::read(out.join(format!("sequences/{seq}/lidar/{k:06}.bin"))).unwrap();
        for r in bin.chunks_exact(20) {
            let f = |i: usize| {
                f32::from_le_bytes([r[4 * i], r[4 * i + 1], r[4 * i + 2], r[4 * i + 3]]) as f64
            };
            let (x, y, z, dt) = (f(0), f(1), f(2), f(4));
            // (in the LiDAR frame at the point's own time: the row's angles
            // within the angular noise, 0.05 deg per axis)
            let i = ((dt + 0.1) * 200_000.0).round() as usize - 1;
            let (az, zen) = rows[i];
            let el = z.atan2(x.hypot(y)).to_degrees();
            let daz = (y.atan2(x).to_degrees() - az + 180.0).rem_euclid(360.0) - 180.0;
            assert!(
                (el - (90.0 - zen)).abs() < 0.3 && daz.abs() < 0.3,
                "frame {k}, row {i}: ({az}, {zen}) read as azimuth off {daz}, elevation {el}"
            );
            match zen {
                60.0 => high += 1,
                _ => low += 1,
            }
        }
    }
    // a seventh of the rows look down: their share of the returns (the
    // ground ahead at -5 deg; the sky at +30 returns little)
    assert!(low > 100 && high > 100, "{low} low, {high} high");
}
