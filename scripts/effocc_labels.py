#!/usr/bin/env python3
"""Lays out a kennel dataset's Occ3D labels as BEVDet / EFFOcc read them.

EFFOcc's loader (BEVDet's LoadOccGTFromFile) and its evaluation open
os.path.join(info["occ_path"], "labels.npz"). kennel writes each frame's
Occ3D labels as one file, sequences/SEQ/occ3d/FFFFFF.npz, with the keys
those loaders read (semantics, mask_lidar, mask_camera). This script links
each keyframe's file as OUT/effocc/sequences/SEQ/occ3d/FFFFFF/labels.npz
(relative symlinks: nothing is copied, the dataset's own files are left as
they are) and writes OUT/effocc/kennel_infos_{train,val}.pkl, the infos
with occ_path set to those directories (paths relative to OUT, as in the
dataset's own infos). Needs numpy (the infos hold numpy
arrays) and nothing else.

    python3 scripts/effocc_labels.py OUT
"""
import os
import pickle
import sys

LINK_ROOT = "effocc"


def effocc_infos(root, split):
    """The split's infos with occ_path at a directory holding labels.npz
    (made if missing), as EFFOcc expects; returns the infos' dict."""
    with open(os.path.join(root, "infos", f"kennel_infos_{split}.pkl"), "rb") as f:
        data = pickle.load(f)
    for info in data["infos"]:
        label_dir = os.path.join(LINK_ROOT, os.path.splitext(info["occ3d_path"])[0])
        os.makedirs(os.path.join(root, label_dir), exist_ok=True)
        link = os.path.join(root, label_dir, "labels.npz")
        target = os.path.relpath(os.path.join(root, info["occ3d_path"]), os.path.dirname(link))
        if os.path.lexists(link):
            if os.readlink(link) != target:
                raise SystemExit(f"{link} exists and points elsewhere")
        else:
            os.symlink(target, link)
        info["occ_path"] = label_dir
    return data


def main(root):
    for split in ("train", "val"):
        data = effocc_infos(root, split)
        out = os.path.join(root, LINK_ROOT, f"kennel_infos_{split}.pkl")
        tmp = out + ".tmp"
        with open(tmp, "wb") as f:
            pickle.dump(data, f)
        os.replace(tmp, out)
        print(f"{out}: {len(data['infos'])} infos, labels under {os.path.join(root, LINK_ROOT)}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: effocc_labels.py OUT")
    main(sys.argv[1])
