#!/usr/bin/env python3
"""Reads a kennel dataset exactly as the SurroundOcc and EFFOcc (BEVDet / mmdet3d)
loaders do, with numpy and pickle only. Usage: check_loaders.py DATASET_DIR"""
import json
import os
import pickle
import sys

import numpy as np


def fail(msg):
    print("check_loaders: FAIL:", msg)
    sys.exit(1)


def main(root):
    meta = json.load(open(os.path.join(root, "dataset.json")))
    grid = meta["grid"]
    if grid["dims"] != [64, 64, 16] or abs(grid["voxel_m"] - 0.4) > 1e-6:
        fail(f"grid {grid}")
    n_infos = 0
    for split in ("train", "val"):
        with open(os.path.join(root, "infos", f"kennel_infos_{split}.pkl"), "rb") as f:
            data = pickle.load(f)  # as SurroundOcc's NuScenes-style dataset does
        twin = json.load(open(os.path.join(root, "infos", f"kennel_infos_{split}.json")))
        if data != twin:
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
                if not set(np.unique(o3[k])) <= {0, 1}:
                    fail(f"{k} not 0/1")
            # mmdet3d LoadPointsFromFile: float32 reshaped to (-1, load_dim=5)
            pts = np.fromfile(os.path.join(root, info["lidar_path"]), dtype=np.float32).reshape(-1, 5)
            if len(pts) < 1000:
                fail(f"only {len(pts)} LiDAR points")
            if pts[:, 4].min() < -0.1001 or pts[:, 4].max() > 0:
                fail("dt outside [-0.1, 0]")
            if info["frame_idx"] == 0:
                # frame 0's points can be motion-corrected: the IMU and the
                # trace begin before its first point (frame time 0 + dt)
                seq_dir = os.path.dirname(os.path.dirname(os.path.join(root, info["lidar_path"])))
                for table in ("imu.csv", "trace.csv"):
                    t0 = float(np.loadtxt(os.path.join(seq_dir, table), delimiter=",", skiprows=1, usecols=0, max_rows=1))
                    if t0 > pts[:, 4].min() + 1e-6:
                        fail(f"{table} starts at {t0} s, after frame 0's first point ({pts[:, 4].min()} s)")
            r = np.linalg.norm(pts[:, :3], axis=1)
            if r.min() < 0.1:
                fail("point inside the 0.1 m blind zone")
            for cam in ("PAL", "THERMAL", "POLAR"):
                c = info["cams"][cam]
                for key in ("data_path", "type", "timestamp", "sensor2lidar_rotation", "sensor2lidar_translation", "cam_intrinsic", "distortion"):
                    if key not in c:
                        fail(f"cams.{cam} lacks {key}")
                if not os.path.isfile(os.path.join(root, c["data_path"])):
                    fail(f"cams.{cam}.data_path missing")
                rot = np.array(c["sensor2lidar_rotation"])
                if rot.shape != (3, 3) or abs(abs(np.linalg.det(rot)) - 1) > 1e-5:
                    fail(f"cams.{cam}.sensor2lidar_rotation not orthonormal")
            if "ocam" not in info["cams"]["PAL"]:
                fail("PAL without ocam parameters")
            q = np.array(info["ego2global_rotation"])
            if abs(np.linalg.norm(q) - 1) > 1e-5:
                fail("ego2global_rotation not a unit quaternion")
            n_infos += 1
    print(f"check_loaders: ok, {n_infos} keyframes read as SurroundOcc / EFFOcc do")


if __name__ == "__main__":
    main(sys.argv[1])
