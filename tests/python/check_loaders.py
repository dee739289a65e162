#!/usr/bin/env python3
"""Reads a kennel dataset exactly as the SurroundOcc and EFFOcc (BEVDet / mmdet3d)
loaders do, with numpy and pickle only. Usage: check_loaders.py DATASET_DIR
[lidar|gravity] (the grid frame the dataset must have). It runs
scripts/effocc_labels.py on the dataset, which adds DATASET_DIR/effocc/ (links
and info files): point it at a copy if the dataset must stay as it is."""
import json
import os
import pickle
import struct
import sys
import zlib

import numpy as np


def fail(msg):
    print("check_loaders: FAIL:", msg)
    sys.exit(1)


def as_lists(v):
    """The pickle's content with its numpy arrays as lists: the JSON twin's form."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: as_lists(x) for k, x in v.items()}
    if isinstance(v, list):
        return [as_lists(x) for x in v]
    return v


def read_png_gray16(path):
    """A 16-bit greyscale PNG (kennel's depth images) with zlib alone."""
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        fail(f"{path}: not a PNG")
    pos, idat = 8, b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if (depth, color, interlace) != (16, 0, 0):
                fail(f"{path}: not 16-bit greyscale")
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride, bpp = 2 * w, 2
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return np.frombuffer(b"".join(rows), ">u2").reshape(h, w)


def rotations(q):
    """(N, 3, 3) rotation matrices of (N, 4) quaternions (w, x, y, z)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def motion_corrected(pts, trace, t_frame, info):
    """The points moved from the LiDAR at their own time (frame time + dt) to
    the LiDAR at the frame time, through trace.csv's world_from_base
    (interpolated: linear, quaternions normalized) and the info's lidar2ego."""
    base_r = rotations(np.array([info["lidar2ego_rotation"]]))[0]
    base_t = np.array(info["lidar2ego_translation"])

    def world_from_lidar(t):
        i = np.clip(np.searchsorted(trace[:, 0], t), 1, len(trace) - 1)
        a, b = trace[i - 1], trace[i]
        f = ((t - a[:, 0]) / (b[:, 0] - a[:, 0]))[:, None]
        sign = np.where((a[:, 4:8] * b[:, 4:8]).sum(1) < 0, -1.0, 1.0)[:, None]
        r = rotations(a[:, 4:8] * (1 - f) + sign * b[:, 4:8] * f)
        return r @ base_r, r @ base_t + a[:, 1:4] * (1 - f) + b[:, 1:4] * f

    r, t = world_from_lidar(t_frame + pts[:, 4].astype(float))
    r0, t0 = world_from_lidar(np.array([t_frame]))
    world = np.einsum("nij,nj->ni", r, pts[:, :3]) + t
    return (world - t0) @ r0[0]


def depth_error(root, cam, c, points):
    """The median relative difference between the points' z in the camera
    (through SurroundOcc's lidar2img) and the camera's depth image where they
    land (the info's Brown-Conrady distortion applied, which lidar2img leaves out)."""
    h = np.c_[points, np.ones(len(points))] @ surroundocc_camera(c).T
    h = h[h[:, 2] > 0.5]
    k = c["cam_intrinsic"]
    k1, k2, p1, p2, k3 = c["distortion"]
    x, y = (h[:, 0] / h[:, 2] - k[0, 2]) / k[0, 0], (h[:, 1] / h[:, 2] - k[1, 2]) / k[1, 1]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    u = k[0, 0] * (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)) + k[0, 2]
    v = k[1, 1] * (y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y) + k[1, 2]
    gt_dir = {"THERMAL": "thermal_depth", "POLAR": "polar_depth"}[cam]
    seq_dir = os.path.dirname(os.path.dirname(c["data_path"]))
    name = os.path.basename(c["data_path"]).rsplit(".", 1)[0] + ".png"
    depth_mm = read_png_gray16(os.path.join(root, seq_dir, "gt", gt_dir, name)).astype(float)
    rows, cols = depth_mm.shape
    # within the distortion polynomial's range (|x|, |y| < 0.6) and the image
    ok = (np.abs(x) < 0.6) & (np.abs(y) < 0.6) & (u > -0.5) & (v > -0.5) & (u < cols - 0.5) & (v < rows - 0.5)
    seen = depth_mm[np.rint(v[ok]).astype(int), np.rint(u[ok]).astype(int)]
    z_mm = h[ok, 2] * 1000.0
    hit = seen > 0
    if hit.sum() < 100:
        fail(f"cams.{cam}: only {hit.sum()} LiDAR points on the image")
    return np.median(np.abs(seen[hit] - z_mm[hit]) / z_mm[hit])


def surroundocc_camera(cam_info):
    """SurroundOcc's CustomNuScenesOccDataset.get_data_info, per camera: the
    lidar2img of the intrinsic padded to 4x4 and the extrinsic, both ways it
    reads them (lidar2cam, else sensor2lidar_*)."""
    lidar2cam_r = np.linalg.inv(cam_info["sensor2lidar_rotation"])
    lidar2cam_t = cam_info["sensor2lidar_translation"] @ lidar2cam_r.T
    lidar2cam_rt = np.eye(4)
    lidar2cam_rt[:3, :3] = lidar2cam_r.T
    lidar2cam_rt[3, :3] = -lidar2cam_t
    if not np.allclose(cam_info["lidar2cam"].T, lidar2cam_rt, atol=1e-6):
        fail("lidar2cam disagrees with sensor2lidar_rotation / _translation")
    intrinsic = cam_info["cam_intrinsic"]
    viewpad = np.eye(4)
    viewpad[: intrinsic.shape[0], : intrinsic.shape[1]] = intrinsic
    return viewpad @ lidar2cam_rt.T


def points_in_occupied(info, points, dense, grid_frame):
    """The fraction of `points` (LiDAR frame at the frame time) inside the
    label grid that lie in an occupied voxel of `dense` once moved into the
    grid's frame by the info's lidar2grid (a rotation: the identity for the
    LiDAR grid, the tilt for the gravity grid)."""
    m = info["lidar2grid"]
    if not isinstance(m, np.ndarray) or m.shape != (4, 4) or m.dtype != np.float64:
        fail("lidar2grid is not a float64 4x4 array")
    r = m[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0 or np.abs(m[:3, 3]).max() > 1e-9:
        fail("lidar2grid is not a rotation")
    if grid_frame == "lidar" and not np.array_equal(m, np.eye(4)):
        fail("lidar2grid is not the identity for the LiDAR grid")
    g = points @ r.T
    idx = np.floor((g - np.array([-12.8, -12.8, -2.4])) / 0.4).astype(int)
    inside = np.all((idx >= 0) & (idx < np.array([64, 64, 16])), axis=1)
    idx = idx[inside]
    return float((dense[idx[:, 0], idx[:, 1], idx[:, 2]] > 0).mean())


def mmdet3d_annotations(info):
    """mmdet3d's NuScenesDataset.get_ann_info (use_valid_flag, with_velocity)."""
    mask = info["valid_flag"]
    boxes = info["gt_boxes"][mask]
    names = info["gt_names"][mask]
    velocity = info["gt_velocity"][mask]
    velocity[np.isnan(velocity[:, 0])] = [0.0, 0.0]
    boxes = np.concatenate([boxes, velocity], axis=-1)
    if boxes.shape != (0, 9) or len(names) or (info["num_lidar_pts"] > 0).any():
        fail(f"annotations: boxes {boxes.shape}")


def main(root, want_grid_frame=None):
    meta = json.load(open(os.path.join(root, "dataset.json")))
    if want_grid_frame is not None and meta["grid_frame"] != want_grid_frame:
        fail(f"dataset.json: grid_frame {meta['grid_frame']!r}, expected {want_grid_frame!r}")
    grid = meta["grid"]
    if grid["dims"] != [64, 64, 16] or abs(grid["voxel_m"] - 0.4) > 1e-6:
        fail(f"grid {grid}")
    conf = meta["config"]["dataset"]
    keyframes = len(range(0, conf["frames"], conf["keyframe_stride"]))
    want_infos = keyframes * len(meta["sequences"])
    n_infos = 0
    depth_errors = {"raw": [], "corrected": []}
    grid_fraction = []
    for split in ("train", "val"):
        with open(os.path.join(root, "infos", f"kennel_infos_{split}.pkl"), "rb") as f:
            data = pickle.load(f)  # as SurroundOcc's NuScenes-style dataset does
        twin = json.load(open(os.path.join(root, "infos", f"kennel_infos_{split}.json")))
        if as_lists(data) != twin:
            fail(f"{split}: pickle and JSON twin differ")
        if not data["metadata"]["version"].startswith("kennel-"):
            fail("metadata.version")
        infos = sorted(data["infos"], key=lambda e: e["timestamp"])
        if infos != data["infos"]:
            fail(f"{split}: infos not sorted by timestamp")
        for info in infos:
            for key in ("token", "scene_token", "frame_idx", "timestamp", "scene_type", "lighting",
                        "lidar_path", "occ_path", "occ3d_path", "lidar2ego_translation", "lidar2ego_rotation",
                        "ego2global_translation", "ego2global_rotation", "cams"):
                if key not in info:
                    fail(f"info {info.get('token')} lacks {key}")
            if not isinstance(info["timestamp"], int):
                fail("timestamp is not an int (microseconds)")
            # SurroundOcc: occupied voxels as (N, 4) int64 [x, y, z, label]
            occ = np.load(os.path.join(root, info["occ_path"]))
            if occ.dtype != np.int64 or occ.ndim != 2 or occ.shape[1] != 4:
                fail(f"occ {occ.dtype} {occ.shape}")
            if occ.size and (occ[:, :3].min() < 0 or occ[:, 0].max() > 63 or occ[:, 1].max() > 63 or occ[:, 2].max() > 15):
                fail("occ voxel index out of the grid")
            if occ.size and (occ[:, 3].min() < 1 or occ[:, 3].max() > 12):
                fail("occ label outside 1..12")
            dense = np.zeros((64, 64, 16), np.uint8)
            dense[occ[:, 0], occ[:, 1], occ[:, 2]] = occ[:, 3]
            # Occ3D / EFFOcc: dense semantics plus masks
            o3 = np.load(os.path.join(root, info["occ3d_path"]))
            for k in ("semantics", "semantics_oracle", "mask_lidar", "mask_camera", "mask_thermal", "mask_polar"):
                if o3[k].dtype != np.uint8 or o3[k].shape != (64, 64, 16):
                    fail(f"occ3d {k}: {o3[k].dtype} {o3[k].shape}")
            # 255 (ignore, protocol) is no occupied voxel in the occ rows
            sem = np.where(o3["semantics"] == 255, 0, o3["semantics"])
            if not np.array_equal(sem, dense):
                fail("occ3d semantics disagree with the SurroundOcc occ file")
            for k in ("mask_lidar", "mask_camera", "mask_thermal", "mask_polar"):
                if not set(np.unique(o3[k])) <= {0, 1} or o3[k].max() != 1:
                    fail(f"{k} not 0/1 or observes nothing")
            mmdet3d_annotations(info)
            if info["sweeps"] != []:
                fail("sweeps")
            # mmdet3d LoadPointsFromFile: float32 reshaped to (-1, load_dim=5)
            pts = np.fromfile(os.path.join(root, info["lidar_path"]), dtype=np.float32).reshape(-1, 5)
            if len(pts) < 1000:
                fail(f"only {len(pts)} LiDAR points")
            if pts[:, 4].min() < -0.1001 or pts[:, 4].max() > 0:
                fail("dt outside [-0.1, 0]")
            # intensity is the sensor's reflectivity byte, as a float
            code = pts[:, 3]
            if code.min() < 0 or code.max() > 255 or np.any(code != np.round(code)):
                fail("intensity not a whole reflectivity code 0..255")
            # the robot's own body is not in the sweep: no point inside the
            # Go2's box under the LiDAR on its back (0.70 x 0.31 m and its
            # legs, turned with the mount; the operator passing it keeps out)
            yaw = np.radians(meta.get("lidar_mount_yaw_deg", 0.0))
            bx = np.cos(yaw) * pts[:, 0] - np.sin(yaw) * pts[:, 1]
            by = np.sin(yaw) * pts[:, 0] + np.cos(yaw) * pts[:, 1]
            inside = (np.abs(bx) < 0.4) & (np.abs(by) < 0.2) & (pts[:, 2] > -0.6) & (pts[:, 2] < 0.05)
            if inside.any():
                fail(f"{inside.sum()} LiDAR points inside the robot's own body")
            if info["frame_idx"] == 0:
                # frame 0's points can be motion-corrected: the IMU and the
                # trace begin before its first point (frame time 0 + dt)
                seq_dir = os.path.dirname(os.path.dirname(os.path.join(root, info["lidar_path"])))
                for table in ("imu.csv", "trace.csv"):
                    t0 = float(np.loadtxt(os.path.join(seq_dir, table), delimiter=",", skiprows=1, usecols=0, max_rows=1))
                    if t0 > pts[:, 4].min() + 1e-6:
                        fail(f"{table} starts at {t0} s, after frame 0's first point ({pts[:, 4].min()} s)")
            seq_dir = os.path.dirname(os.path.dirname(os.path.join(root, info["lidar_path"])))
            trace = np.loadtxt(os.path.join(seq_dir, "trace.csv"), delimiter=",", skiprows=1, usecols=range(8))
            corrected = motion_corrected(pts, trace, info["frame_idx"] / meta["frame_rate_hz"], info)
            r = np.linalg.norm(pts[:, :3], axis=1)
            if r.min() < 0.1:
                fail("point inside the 0.1 m blind zone")
            grid_fraction.append(points_in_occupied(info, corrected, dense, meta["grid_frame"]))
            for cam in ("PAL", "THERMAL", "POLAR"):
                c = info["cams"][cam]
                for key in ("data_path", "type", "timestamp", "sensor2lidar_rotation", "sensor2lidar_translation", "cam_intrinsic", "distortion"):
                    if key not in c:
                        fail(f"cams.{cam} lacks {key}")
                if not os.path.isfile(os.path.join(root, c["data_path"])):
                    fail(f"cams.{cam}.data_path missing")
                for key, shape in (("sensor2lidar_rotation", (3, 3)), ("sensor2lidar_translation", (3,)), ("lidar2cam", (4, 4))):
                    if not isinstance(c[key], np.ndarray) or c[key].shape != shape or c[key].dtype != np.float64:
                        fail(f"cams.{cam}.{key} is not a float64 array of shape {shape}")
                rot = c["sensor2lidar_rotation"]
                if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6):
                    fail(f"cams.{cam}.sensor2lidar_rotation not orthonormal")
                if cam == "PAL":
                    continue
                if not isinstance(c["cam_intrinsic"], np.ndarray) or c["cam_intrinsic"].shape != (3, 3):
                    fail(f"cams.{cam}.cam_intrinsic is not a 3x3 array")
                for which, p in (("raw", pts[:, :3]), ("corrected", corrected)):
                    depth_errors[which].append(depth_error(root, cam, c, p))
                # BEVDet / EFFOcc: the camera on the base, as a unit quaternion
                if abs(np.linalg.norm(c["sensor2ego_rotation"]) - 1) > 1e-5 or len(c["ego2global_translation"]) != 3:
                    fail(f"cams.{cam}: sensor2ego / ego2global")
            if "ocam" not in info["cams"]["PAL"]:
                fail("PAL without ocam parameters")
            q = np.array(info["ego2global_rotation"])
            if abs(np.linalg.norm(q) - 1) > 1e-5:
                fail("ego2global_rotation not a unit quaternion")
            n_infos += 1
    # the LiDAR points land where the cameras see them: with the infos'
    # calibration, and once moved to the frame time with trace.csv and their
    # dt, within 3 % of the depth images' z (median; 0.5-1.4 % measured at
    # divisor 8, where a thermal pixel is 0.6 deg and edges weigh); the
    # correction must help (1.2-5.7 % before it)
    raw, fixed = np.mean(depth_errors["raw"]), np.max(depth_errors["corrected"])
    print(f"check_loaders: LiDAR against the depth images: median error {fixed:.4f} at most after the motion correction, {raw:.4f} on average before")
    if fixed > 0.03 or np.mean(depth_errors["corrected"]) >= raw:
        fail(f"LiDAR against the depth images: median error {fixed:.4f} after the motion correction (mean before {raw:.4f})")
    # in the label grid's frame (lidar2grid), the motion-corrected points
    # lie in occupied voxels (99.7-100 % measured in the LiDAR frame)
    worst = min(grid_fraction)
    print(f"check_loaders: {worst:.4f} of a frame's points in the grid at least lie in occupied voxels ({meta['grid_frame']} grid)")
    if worst < 0.95:
        fail(f"only {worst:.4f} of a frame's points through lidar2grid lie in occupied voxels")
    if n_infos != want_infos:
        fail(f"{n_infos} infos, expected {want_infos} ({keyframes} keyframes x {len(meta['sequences'])} sequences)")
    effocc_layout(root)
    print(f"check_loaders: ok, {n_infos} keyframes read as SurroundOcc / EFFOcc do")


def effocc_layout(root):
    """scripts/effocc_labels.py's layout, read as BEVDet / EFFOcc's
    LoadOccGTFromFile and evaluation do: os.path.join(occ_path, "labels.npz")."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
    import effocc_labels

    effocc_labels.main(root)
    effocc_labels.main(root)  # a second run keeps the links
    for split in ("train", "val"):
        with open(os.path.join(root, "effocc", f"kennel_infos_{split}.pkl"), "rb") as f:
            infos = pickle.load(f)["infos"]
        for info in infos:
            gt = np.load(os.path.join(root, info["occ_path"], "labels.npz"))
            own = np.load(os.path.join(root, info["occ3d_path"]))
            for k in ("semantics", "mask_lidar", "mask_camera"):
                if not np.array_equal(gt[k], own[k]):
                    fail(f"EFFOcc layout: {info['occ_path']}: {k} differs from {info['occ3d_path']}")


if __name__ == "__main__":
    # the dataset's folder, and optionally the grid frame it must have
    main(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
