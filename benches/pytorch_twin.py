#!/usr/bin/env python3
"""PyTorch twin of kennel's tiny VoxelHound (`VoxelHoundConfig::tiny("C+L")`).

A benchmark only, not part of the product: it mirrors, layer by layer, the burn
model in model/src (encoder.rs, vjc.rs, view.rs, lidar.rs, mipf.rs, bev.rs,
voxelhound.rs) and its training loss (losses.rs), so that one CPU training
step of burn (model/benches/step.rs) can be compared with PyTorch on the same
architecture, the same inputs and the same optimizer.

    python3 benches/pytorch_twin.py                 # time 10 train steps + 10 inferences
    python3 benches/pytorch_twin.py --steps 2 --threads 2
    python3 benches/pytorch_twin.py --params        # parameter counts as JSON
    python3 benches/pytorch_twin.py --check         # the Rust unit tests' hand values

The bench's inputs (model/benches/step.rs): batch 1, ERP image ones
(1, 3, 64, 512), LiDAR voxels ones (1, 4, 16, 64, 64), labels 7 where
k % 16 == 0 else 0 over the 64 * 64 * 16 grid (C order x, y, z), the splat
index from fan_rays(8, 64) and depth_bins_m(1, 18, 8), AdamW (lr 4e-4, weight
decay 0.01, burn's defaults beta 0.9 / 0.999, eps 1e-5).

Known differences from burn that this twin cannot remove (none changes the
architecture, the parameter count or the FLOPs):
- burn's flex backend vs ATen kernels (that is what is being compared);
- initial values are random in both (same distributions: burn's default
  KaimingUniform(gain 1/sqrt(3)) equals torch's default conv/linear init);
- BatchNorm's running variance: burn updates it with the biased batch variance,
  torch with the unbiased one (normalisation in training uses the biased one in
  both); only the inference-mode values differ, not the work;
- the losses' host-side bookkeeping (valid indices, per-class 0/1 targets, the
  Lovasz gradient of the sorted ground truth) is done with numpy here, with
  per-element Rust loops in burn; the tensor work (softmax per loss, select of
  the valid voxels, sort, the dot products) is the same;
- sort ties (equal errors) may be ordered differently, which can move the
  Lovasz loss value by a rounding amount, never its definition.

Timing note: with --threads 2 on a 2-core machine where another process keeps
a core busy, ATen's OpenMP workers wait on a descheduled peer and a step can
take 10x longer (seen: ~1.6-3.4 s vs ~155 ms with --threads 1); the output
carries the 1-minute load average so such a run can be recognised.
"""

import argparse
import json
import math
import os
import statistics
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

# ---------------------------------------------------------------------------
# grid.rs
GRID_XY = 64
GRID_Z = 16
VOXEL_M = np.float32(0.4)
X_MIN_M = np.float32(-12.8)
Z_MIN_M = np.float32(-2.4)
NUM_CLASSES = 13

# losses.rs
IGNORE = 255
EPS = 1e-7

# voxelhound.rs: VoxelHoundConfig::tiny("C+L")
TINY = dict(
    image_in=3,  # C: the ERP strip, RGB
    image_width=8,
    image_blocks=1,
    image_channels=16,
    vjc=True,
    vjc_hidden=16,
    depth_bins=8,
    depth_min_m=1.0,
    depth_max_m=18.0,
    image_bev_channels=8,
    lidar_voxel_m=0.4,
    lidar_stride=1,
    lidar_width=4,
    fused_channels=16,  # fusion = Mipf
    prompt_dim=8,
    heads=8,
    bev_width=16,
    bev_layers=1,
)

# ---------------------------------------------------------------------------
# The burn model's parameter count, derived by hand from the Rust init code
# (burn 0.22.1 defaults: Conv1d/2d/3d, ConvTranspose2d and Linear have a bias
# unless `.with_bias(false)`; BatchNorm has gamma and beta as Params and
# running mean / var as RunningState).
#
# Image branch C (EncoderConfig::new(3).with_width(8).with_blocks(1).with_out_channels(16)):
#   stem 7x7 3->8 no bias                       1176   stem_bn(8)        16
#   stage 0: block 8->8 s1 (no down):  conv1 576 + bn 16 + conv2 576 + bn 16   = 1184
#   stage 1: block 8->16 s2: 1152+32 + 2304+32 + down 1x1 128+32              = 3680
#   stage 2: block 16->32 s2: 4608+64 + 9216+64 + down 512+64                 = 14528
#   stage 3: block 32->64 s2: 18432+128 + 36864+128 + down 2048+128           = 57728
#   lateral 1x1 (bias) 16->16 272, 32->16 528, 64->16 1040                     = 1840
#   smooth 3x3 16->16 (bias)                                                   = 2320
#   encoder                                                                    = 82472
#   VJC: conv1d 16->16 k3 784, conv1d 16->16 k3 784, regress Linear 16->1 17   = 1585
#   LiftSplat head 1x1 16 -> 8 bins + 8 channels (bias)                        = 272
#   image branch                                                               = 84329
# LiDAR (width 4, stride 1): conv3d 4->4 k3 (bias) 436 + bn(4) 8               = 444
#   BEV channels = 4 x 16 (lidar_z = round(16 * 0.4 / 0.4) = 16)               = 64
# MIPF (64, [8], 16, prompt 8, heads 8): phi_l 64->16 1040; branch: phi 8->16
#   144, mlp1 16->16 272, mlp2 16->8 136; w_k 8->16 144, w_v 144, gamma 272    = 2152
# BEV (16, width 16, layers 1): stage1 2 x (3x3 16->16 no bias 2304 + bn 32)
#   4672; stage2 (16->32 s2 4608+64) + (32->32 9216+64) 13952; up1 1x1 16->16
#   272; up2 ConvT 2x2 32->16 2064; head 1x1 32->208 6864                      = 27824
# Total trainable                                                  = 114749
# BatchNorm channels: encoder 360, LiDAR 4, BEV 96 = 460, so 920 running-stat
# values. burn's `Module::num_params()` visits RunningState tensors with
# `visit_float` (burn-core 0.22.1 module/param/running.rs), so it reports
# 114749 + 920 = 115669 for the same model.
BURN_TRAINABLE_PARAMS = 114749
BURN_NUM_PARAMS_WITH_RUNNING_STATS = 115669
BURN_TRAINABLE_BY_MODULE = {
    "images.0.encoder": 82472,
    "images.0.vjc": 1585,
    "images.0.view": 272,
    "lidar": 444,
    "mipf": 2152,
    "bev": 27824,
}


def burn_param_count(cfg):
    """The same count, computed by walking the Rust init code's loops (a second
    derivation of the constants above): returns (trainable, bn_channels), the
    trainable count including BatchNorm's gamma and beta (2 per channel)."""
    conv = lambda cin, cout, k, bias=True, dims=2: cin * cout * k**dims + (cout if bias else 0)
    lin = lambda i, o: i * o + o
    total, bn = 0, 0
    # encoder.rs
    w = cfg["image_width"]
    widths = [w, 2 * w, 4 * w, 8 * w]
    total += conv(cfg["image_in"], w, 7, bias=False)
    bn += w
    cin = w
    for s, cout in enumerate(widths):
        stride = 1 if s == 0 else 2
        blocks = [(cin, cout, stride)] + [(cout, cout, 1)] * (max(cfg["image_blocks"], 1) - 1)
        for bi, bo, bs in blocks:
            total += conv(bi, bo, 3, bias=False) + conv(bo, bo, 3, bias=False)
            bn += 2 * bo
            if bs != 1 or bi != bo:
                total += conv(bi, bo, 1, bias=False)
                bn += bo
        cin = cout
    oc = cfg["image_channels"]
    total += sum(conv(c, oc, 1) for c in widths[1:]) + conv(oc, oc, 3)
    # vjc.rs
    h = cfg["vjc_hidden"]
    total += conv(oc, h, 3, dims=1) + conv(h, h, 3, dims=1) + lin(h, 1)
    # view.rs
    total += conv(oc, cfg["depth_bins"] + cfg["image_bev_channels"], 1)
    # lidar.rs
    lw = cfg["lidar_width"]
    halvings = int(math.log2(cfg["lidar_stride"]))
    total += conv(4, lw, 3, dims=3) + halvings * conv(lw, lw, 3, dims=3)
    bn += lw * (1 + halvings)
    z = round(GRID_Z * 0.4 / cfg["lidar_voxel_m"])
    for _ in range(halvings):
        z = -(-z // 2)
    lidar_bev = lw * z
    # mipf.rs
    d, dp = cfg["fused_channels"], cfg["prompt_dim"]
    total += conv(lidar_bev, d, 1)
    total += conv(cfg["image_bev_channels"], d, 1) + lin(d, d) + lin(d, dp)
    total += 2 * lin(dp, d) + conv(d, d, 1)
    # bev.rs
    w1, w2 = cfg["bev_width"], 2 * cfg["bev_width"]
    for ci, co in [(d, w1)] + [(w1, w1)] * cfg["bev_layers"] + [(w1, w2)] + [(w2, w2)] * cfg["bev_layers"]:
        total += conv(ci, co, 3, bias=False)
        bn += co
    total += conv(w1, w1, 1) + (w2 * w1 * 4 + w1) + conv(2 * w1, GRID_Z * NUM_CLASSES, 1)
    return total + 2 * bn, bn


# ---------------------------------------------------------------------------
# view.rs: rays, depth bins, splat index (all in f32 like the Rust code)
def fan_rays(h, w):
    """fan_rays(h, w): (origins (h*w, 3), directions (h*w, 3)) float32."""
    tau = np.float32(2.0 * math.pi)  # std::f32::consts::TAU
    dirs = np.empty((h * w, 3), dtype=np.float32)
    for y in range(h):
        for x in range(w):
            az = tau * (np.float32(x) + np.float32(0.5)) / np.float32(w)
            el = np.float32(0.3) - np.float32(0.6) * (np.float32(y) + np.float32(0.5)) / np.float32(h)
            # f32::cos/sin (glibc cosf/sinf, < 1 ulp): the f64 value rounded to f32
            ce = np.float32(math.cos(float(el)))
            dirs[y * w + x] = [
                ce * np.float32(math.cos(float(az))),
                ce * np.float32(math.sin(float(az))),
                np.float32(math.sin(float(el))),
            ]
    return np.zeros((h * w, 3), dtype=np.float32), dirs


def depth_bins_m(min_m, max_m, count):
    step = (np.float32(max_m) - np.float32(min_m)) / np.float32(count)
    return [np.float32(min_m) + (np.float32(k) + np.float32(0.5)) * step for k in range(count)]


def splat_index(origins, directions, depths):
    """SplatIndex::new: bin-major, per (depth bin, pixel) the BEV cell
    ix * 64 + iy, or 64 * 64 (the dump cell) outside the grid. Also returns the
    smallest distance of a voxel coordinate to a cell edge (so a 1-ulp
    difference in cos/sin could not move a point across one when it is large)."""
    dump = GRID_XY * GRID_XY
    cells = []
    margin = float("inf")
    for d in depths:
        p = origins + np.float32(d) * directions  # f32
        fi = (p[:, 0] - X_MIN_M) / VOXEL_M
        fj = (p[:, 1] - X_MIN_M) / VOXEL_M
        fk = (p[:, 2] - Z_MIN_M) / VOXEL_M
        i, j, k = np.floor(fi), np.floor(fj), np.floor(fk)
        inside = (i >= 0) & (j >= 0) & (k >= 0) & (i < GRID_XY) & (j < GRID_XY) & (k < GRID_Z)
        for f in (fi, fj, fk):
            margin = min(margin, float(np.min(np.abs(f - np.round(f)))))
        cells.append(np.where(inside, i * GRID_XY + j, dump).astype(np.int64))
    return torch.from_numpy(np.concatenate(cells)), margin


# ---------------------------------------------------------------------------
# encoder.rs
def conv2d(cin, cout, k, stride=1, bias=False):
    # encoder.rs `conv`: explicit symmetric padding k / 2, no bias
    return nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, bias=bias)


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = conv2d(cin, cout, 3, stride)
        self.bn1 = nn.BatchNorm2d(cout)  # eps 1e-5, momentum 0.1 as burn
        self.conv2 = conv2d(cout, cout, 3, 1)
        self.bn2 = nn.BatchNorm2d(cout)
        self.down = None
        if stride != 1 or cin != cout:
            self.down = nn.Sequential(conv2d(cin, cout, 1, stride), nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        skip = x if self.down is None else self.down(x)
        return F.relu(y + skip)


class Encoder(nn.Module):
    def __init__(self, in_channels, width, blocks, out_channels):
        super().__init__()
        w = width
        widths = [w, 2 * w, 4 * w, 8 * w]
        self.stem = conv2d(in_channels, w, 7, 2)
        self.stem_bn = nn.BatchNorm2d(w)
        self.pool = nn.MaxPool2d(3, stride=2, padding=1)
        stages = []
        cin = w
        for s, cout in enumerate(widths):
            stride = 1 if s == 0 else 2
            bl = [BasicBlock(cin, cout, stride)]
            for _ in range(1, max(blocks, 1)):
                bl.append(BasicBlock(cout, cout, 1))
            stages.append(nn.ModuleList(bl))
            cin = cout
        self.stages = nn.ModuleList(stages)
        # Conv2dConfig defaults: valid padding, bias
        self.lateral = nn.ModuleList([nn.Conv2d(c, out_channels, 1) for c in widths[1:]])
        # PaddingConfig2d::Same with a 3x3 kernel: 1 each side; bias
        self.smooth = nn.Conv2d(out_channels, out_channels, 3, padding=1)

    def up(self, x):
        return F.interpolate(x, scale_factor=2.0, mode="nearest")

    def forward(self, image):
        x = self.pool(F.relu(self.stem_bn(self.stem(image))))
        levels = []
        for stage in self.stages:
            for block in stage:
                x = block(x)
            levels.append(x)
        top = self.lateral[2](levels[3])
        top = self.up(top) + self.lateral[1](levels[2])
        top = self.up(top) + self.lateral[0](levels[1])
        return self.smooth(top)


# ---------------------------------------------------------------------------
# vjc.rs
def shift_rows(f, rows):
    b, _, h, w = f.shape
    centres = lambda n: (torch.arange(n, dtype=torch.float32) * 2.0 + 1.0) / n - 1.0
    gx = centres(w).reshape(1, 1, w).expand(b, h, w)
    dh = (rows * (2.0 / h)).reshape(b, 1, 1).expand(b, h, w)
    gy = centres(h).reshape(1, h, 1).expand(b, h, w) + dh
    grid = torch.stack([gx, gy], dim=3)
    # GridSampleOptions::default(): bilinear, zeros, align_corners = false
    return F.grid_sample(f, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


class Vjc(nn.Module):
    def __init__(self, channels, hidden):
        super().__init__()
        self.conv1 = nn.Conv1d(channels, hidden, 3, padding=1)  # PaddingConfig1d::Same
        self.conv2 = nn.Conv1d(hidden, hidden, 3, padding=1)
        self.pool = nn.AdaptiveAvgPool1d(1)
        self.regress = nn.Linear(hidden, 1)
        nn.init.zeros_(self.regress.weight)  # Initializer::Zeros: weight and bias
        nn.init.zeros_(self.regress.bias)

    def offset_rows(self, f):
        b, c, h, _ = f.shape
        f_v = f.mean(dim=3).reshape(b, c, h)
        e = F.relu(self.conv2(F.relu(self.conv1(f_v))))
        pooled = self.pool(e)
        return self.regress(pooled.reshape(b, pooled.shape[1])).reshape(b)

    def forward(self, f):
        rows = self.offset_rows(f)
        return shift_rows(f, rows), rows


# ---------------------------------------------------------------------------
# view.rs
class LiftSplat(nn.Module):
    def __init__(self, in_channels, channels, bins):
        super().__init__()
        self.head = nn.Conv2d(in_channels, bins + channels, 1)
        self.bins = bins
        self.channels = channels

    def forward(self, features, cells):
        b, _, h, w = features.shape
        assert cells.numel() == self.bins * h * w, "splat index for another size"
        out = self.head(features)
        depth = F.softmax(out[:, : self.bins], dim=1)  # (B, D, H, W)
        context = out[:, self.bins : self.bins + self.channels]  # (B, C, H, W)
        c, d = self.channels, self.bins
        lifted = context.reshape(b, c, 1, h, w).expand(b, c, d, h, w) * depth.reshape(b, 1, d, h, w).expand(
            b, c, d, h, w
        )
        values = lifted.reshape(b * c, d * h * w).transpose(0, 1)  # (D H W, B C)
        n = GRID_XY * GRID_XY
        bev = torch.zeros(n + 1, b * c, dtype=values.dtype).index_add(0, cells, values)
        return bev[:n].transpose(0, 1).reshape(b, c, GRID_XY, GRID_XY)


class ImageBranch(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.encoder = Encoder(cfg["image_in"], cfg["image_width"], cfg["image_blocks"], cfg["image_channels"])
        self.vjc = Vjc(cfg["image_channels"], cfg["vjc_hidden"]) if cfg["vjc"] else None
        self.view = LiftSplat(cfg["image_channels"], cfg["image_bev_channels"], cfg["depth_bins"])


# ---------------------------------------------------------------------------
# lidar.rs
class LidarEncoder(nn.Module):
    def __init__(self, stride, width):
        super().__init__()
        halvings = int(math.log2(stride))
        convs = [nn.Conv3d(4, width, 3, padding=1)]  # PaddingConfig3d::Same
        for _ in range(halvings):
            convs.append(nn.Conv3d(width, width, 3, stride=2, padding=1))
        self.convs = nn.ModuleList(convs)
        self.norms = nn.ModuleList([nn.BatchNorm3d(width) for _ in convs])
        self.width = width

    def forward(self, voxels):
        x = voxels
        for c, n in zip(self.convs, self.norms):
            x = F.relu(n(c(x)))
        b, ch, z, nx, ny = x.shape
        return x.reshape(b, ch * z, nx, ny)

    def bev_channels(self, z_in):
        z = z_in
        for _ in range(1, len(self.convs)):
            z = -(-z // 2)
        return self.width * z


# ---------------------------------------------------------------------------
# mipf.rs
class PromptBranch(nn.Module):
    def __init__(self, cin, d, dp):
        super().__init__()
        self.phi = nn.Conv2d(cin, d, 1)
        self.mlp1 = nn.Linear(d, d)
        self.mlp2 = nn.Linear(d, dp)


def prompt_attention(queries, keys, values, heads):
    b, n, d = queries.shape
    m = keys.shape[1]
    dh = d // heads
    split = lambda t, length: t.reshape(b, length, heads, dh).transpose(1, 2)  # (B, h, len, dh)
    q, k, v = split(queries, n), split(keys, m), split(values, m)
    scores = q.matmul(k.transpose(2, 3)) / math.sqrt(dh)  # (B, h, N, M)
    out = F.softmax(scores, dim=3).matmul(v)  # (B, h, N, dh)
    return out.transpose(1, 2).reshape(b, n, d)


class Mipf(nn.Module):
    def __init__(self, lidar_channels, image_channels, d, dp, heads):
        super().__init__()
        assert heads > 0 and d % heads == 0
        self.phi_l = nn.Conv2d(lidar_channels, d, 1)
        self.branches = nn.ModuleList([PromptBranch(c, d, dp) for c in image_channels])
        self.w_k = nn.Linear(dp, d)
        self.w_v = nn.Linear(dp, d)
        self.gamma = nn.Conv2d(d, d, 1)
        self.heads = heads

    def forward(self, lidar, images):
        f_l = self.phi_l(lidar)
        b, d, x, y = f_l.shape
        prompts = []
        for br, f_m in zip(self.branches, images):
            g = br.phi(f_m).mean(dim=(2, 3), keepdim=True).reshape(b, d)
            prompts.append(br.mlp2(F.relu(br.mlp1(g))))
        p = torch.stack(prompts, dim=1)  # (B, M, d_p)
        queries = f_l.reshape(b, d, x * y).transpose(1, 2)  # (B, N, D)
        attn = prompt_attention(queries, self.w_k(p), self.w_v(p), self.heads)
        f_attn = attn.transpose(1, 2).reshape(b, d, x, y)
        gate = torch.sigmoid(self.gamma(f_attn))
        return f_l + gate * f_l


# ---------------------------------------------------------------------------
# bev.rs
class ConvBnRelu(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False)
        self.bn = nn.BatchNorm2d(cout)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class BevEncoder(nn.Module):
    def __init__(self, in_channels, width, layers):
        super().__init__()
        w1, w2 = width, 2 * width
        stage = lambda cin, cout, s: nn.ModuleList(
            [ConvBnRelu(cin, cout, s)] + [ConvBnRelu(cout, cout, 1) for _ in range(layers)]
        )
        self.stage1 = stage(in_channels, w1, 1)
        self.stage2 = stage(w1, w2, 2)
        self.up1 = nn.Conv2d(w1, w1, 1)
        self.up2 = nn.ConvTranspose2d(w2, w1, 2, stride=2)
        self.head = nn.Conv2d(2 * w1, GRID_Z * NUM_CLASSES, 1)

    def forward(self, bev):
        a = bev
        for l in self.stage1:
            a = l(a)
        b = a
        for l in self.stage2:
            b = l(b)
        neck = torch.cat([self.up1(a), self.up2(b)], dim=1)
        logits = self.head(neck)
        n, _, x, y = logits.shape
        # channels are (height bin, class): (B, Z, 13, X, Y) -> (B, 13, X, Y, Z)
        return logits.reshape(n, GRID_Z, NUM_CLASSES, x, y).permute(0, 2, 3, 4, 1)


# ---------------------------------------------------------------------------
# voxelhound.rs (subset C+L, fusion MIPF)
class VoxelHound(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.images = nn.ModuleList([ImageBranch(cfg)])
        self.lidar = LidarEncoder(cfg["lidar_stride"], cfg["lidar_width"])
        lidar_z = round(GRID_Z * 0.4 / cfg["lidar_voxel_m"])
        lidar_bev = self.lidar.bev_channels(lidar_z)
        self.mipf = Mipf(
            lidar_bev, [cfg["image_bev_channels"]], cfg["fused_channels"], cfg["prompt_dim"], cfg["heads"]
        )
        self.bev = BevEncoder(cfg["fused_channels"], cfg["bev_width"], cfg["bev_layers"])

    def forward(self, images, lidar, splats):
        bevs, vjc_rows = [], []
        for branch, image, cells in zip(self.images, images, splats):
            f = branch.encoder(image)
            if branch.vjc is not None:
                f, rows = branch.vjc(f)
            else:
                rows = torch.zeros(image.shape[0])
            vjc_rows.append(rows)
            bevs.append(branch.view(f, cells))
        fused = self.mipf(self.lidar(lidar), bevs)
        return self.bev(fused), vjc_rows


# ---------------------------------------------------------------------------
# losses.rs
def valid_indices(labels):
    l = labels.detach().cpu().numpy().astype(np.int64).reshape(-1)
    return l, np.nonzero(l != IGNORE)[0].astype(np.int64)


def mean_over_present_classes(labels, idx, classes, term):
    total, present = None, 0
    lv = labels[idx]
    for cls in range(classes):
        target = (lv == cls).astype(np.float32)
        if not target.any():
            continue
        present += 1
        t = term(cls, target)
        total = t if total is None else total + t
    return torch.zeros(1) if total is None else total / present


def cross_entropy(logits, labels):
    n = logits.shape[0]
    valid = labels != IGNORE
    safe = labels.masked_fill(~valid, 0)
    log_p = F.log_softmax(logits, dim=1).gather(1, safe.reshape(n, 1)).reshape(n)
    valid = valid.float()
    count = valid.sum().clamp_min(1.0)
    return -(log_p * valid).sum() / count


def lovasz_grad(gt_sorted):
    """Gradient of the Lovasz extension of the Jaccard loss (f32, as the Rust loop)."""
    g = gt_sorted.astype(np.float32)
    gts = np.float32(g.sum())
    intersection = gts - np.cumsum(g, dtype=np.float32)
    union = gts + np.cumsum(np.float32(1.0) - g, dtype=np.float32)
    jaccard = np.float32(1.0) - intersection / union
    grad = jaccard.copy()
    grad[1:] = jaccard[1:] - jaccard[:-1]
    return grad


def lovasz_softmax_probs(probs, labels):
    c = probs.shape[1]
    l, idx = valid_indices(labels)
    if len(idx) == 0:
        return torch.zeros(1)
    p = probs.index_select(0, torch.from_numpy(idx))

    def term(cls, fg):
        fg_t = torch.from_numpy(fg)
        errors = (fg_t - p[:, cls]).abs()
        srt, perm = torch.sort(errors, descending=True)
        fg_sorted = fg[perm.numpy()]
        grad = torch.from_numpy(lovasz_grad(fg_sorted))
        return (srt * grad).sum()

    return mean_over_present_classes(l, idx, c, term)


def lovasz_softmax(logits, labels):
    return lovasz_softmax_probs(F.softmax(logits, dim=1), labels)


def bce_with_one(x):
    return -x.clamp_min(EPS).log()


def affinity_terms(p, t):
    t_sum = float(np.float32(t.sum()))
    not_t_sum = float(np.float32(len(t)) - np.float32(t_sum))
    t_t = torch.from_numpy(t)
    intersection = (p * t_t).sum()
    loss = bce_with_one(intersection / p.sum().clamp_min(EPS))
    if t_sum > 0.0:
        loss = loss + bce_with_one(intersection / t_sum)
    if not_t_sum > 0.0:
        true_negative = ((1.0 - p) * (1.0 - t_t)).sum()
        loss = loss + bce_with_one(true_negative / not_t_sum)
    return loss


def geo_scal_loss(logits, labels):
    l, idx = valid_indices(labels)
    if len(idx) == 0:
        return torch.zeros(1)
    p = F.softmax(logits, dim=1).index_select(0, torch.from_numpy(idx))
    occupied = 1.0 - p[:, 0]
    t = (l[idx] != 0).astype(np.float32)
    return affinity_terms(occupied, t)


def sem_scal_loss(logits, labels):
    l, idx = valid_indices(labels)
    c = logits.shape[1]
    if len(idx) == 0:
        return torch.zeros(1)
    p = F.softmax(logits, dim=1).index_select(0, torch.from_numpy(idx))
    return mean_over_present_classes(l, idx, c, lambda cls, t: affinity_terms(p[:, cls], t))


def flatten_voxels(logits, labels):
    b, c, x, y, z = logits.shape
    n = b * x * y * z
    return logits.permute(0, 2, 3, 4, 1).reshape(n, c), labels.reshape(n)


def total_loss(logits, labels):
    l, t = flatten_voxels(logits, labels)
    return cross_entropy(l, t) + lovasz_softmax(l, t) + geo_scal_loss(l, t) + sem_scal_loss(l, t)


# ---------------------------------------------------------------------------
def count_params(model):
    trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)
    running = sum(
        b.numel() for name, b in model.named_buffers() if name.endswith(("running_mean", "running_var"))
    )
    by_module = {}
    for name in ["images.0.encoder", "images.0.vjc", "images.0.view", "lidar", "mipf", "bev"]:
        by_module[name] = sum(p.numel() for p in model.get_submodule(name).parameters())
    top = {
        name: sum(p.numel() for p in getattr(model, name).parameters())
        for name in ["images", "lidar", "mipf", "bev"]
    }
    return trainable, running, top, by_module


def check_faithful(model):
    trainable, running, top, by_module = count_params(model)
    derived, bn_channels = burn_param_count(TINY)
    assert derived == BURN_TRAINABLE_PARAMS, (derived, BURN_TRAINABLE_PARAMS)
    assert derived + 2 * bn_channels == BURN_NUM_PARAMS_WITH_RUNNING_STATS
    assert by_module == BURN_TRAINABLE_BY_MODULE, (by_module, BURN_TRAINABLE_BY_MODULE)
    assert trainable == BURN_TRAINABLE_PARAMS, (trainable, BURN_TRAINABLE_PARAMS)
    assert trainable + running == BURN_NUM_PARAMS_WITH_RUNNING_STATS, (trainable + running,)
    return trainable, running, top, by_module


def bench_inputs():
    image = torch.ones(1, 3, 64, 512)
    lidar = torch.ones(1, 4, 16, 64, 64)
    k = np.arange(64 * 64 * 16)
    labels = torch.from_numpy(((k % 16 == 0).astype(np.int64) * 7).reshape(1, 64, 64, 16))
    bins = depth_bins_m(TINY["depth_min_m"], TINY["depth_max_m"], TINY["depth_bins"])
    cells, margin = splat_index(*fan_rays(8, 64), bins)
    return image, lidar, labels, [cells], margin


def run_checks():
    """The hand computations of the Rust unit tests (view.rs, losses.rs, mipf.rs)."""
    # view.rs splat_cells_follow_the_rays
    origins = np.zeros((2, 3), np.float32)
    dirs = np.array([[1, 0, 0], [0, 1, 0]], np.float32)
    cells, _ = splat_index(origins, dirs, [1.0, 5.0, 20.0])
    cell = lambda i, j: i * GRID_XY + j
    assert cells[0] == cell(34, 32) and cells[1] == cell(32, 34) and cells[2] == cell(44, 32)
    assert cells[4] == GRID_XY * GRID_XY
    assert [float(x) for x in depth_bins_m(1.0, 3.0, 2)] == [1.5, 2.5]
    # losses.rs
    probs = torch.tensor([[0.2, 0.8], [0.7, 0.3], [0.6, 0.4], [0.01, 0.99]])
    labels = torch.tensor([1, 0, 1, IGNORE])
    logits = probs.log()
    ce = cross_entropy(logits, labels).item()
    assert abs(ce - 0.49870) < 1e-4, ce
    g = lovasz_grad(np.array([1.0, 0.0, 1.0]))
    assert abs(g[0] - 0.5) < 1e-6 and abs(g[1] - 1 / 6) < 1e-6
    lv = lovasz_softmax_probs(probs, labels).item()
    want = (0.6 * 0.5 + 0.3 / 6.0 + 0.2 / 3.0 + 0.45) / 2.0
    assert abs(lv - want) < 1e-5, (lv, want)
    geo = geo_scal_loss(logits, labels).item()
    want = -(math.log(0.8) + math.log(0.6) + math.log(0.7))
    assert abs(geo - want) < 1e-4, (geo, want)
    l = [0, 3, 3, 1, IGNORE, 2]
    perfect = torch.tensor([[30.0 if k == c else 0.0 for k in range(4)] for c in l])
    lt = torch.tensor(l)
    for name, fn in [("ce", cross_entropy), ("lovasz", lovasz_softmax), ("geo", geo_scal_loss), ("sem", sem_scal_loss)]:
        x = fn(perfect, lt).item()
        assert abs(x) < 1e-5, (name, x)
    # mipf.rs attention_matches_a_hand_computation / heads_attend_on_their_own_channels
    out = prompt_attention(
        torch.tensor([[[1.0, 0.0]]]), torch.tensor([[[2.0, 0.0], [0.0, 0.0]]]), torch.tensor([[[1.0, 2.0], [3.0, -1.0]]]), 1
    ).flatten()
    w1 = math.exp(math.sqrt(2)) / (math.exp(math.sqrt(2)) + 1)
    assert abs(out[0] - (w1 + 3 * (1 - w1))) < 1e-5 and abs(out[1] - (2 * w1 - (1 - w1))) < 1e-5
    out = prompt_attention(
        torch.tensor([[[1.0, -1.0]]]), torch.tensor([[[1.0, 0.0], [0.0, 1.0]]]), torch.tensor([[[10.0, 20.0], [30.0, 40.0]]]), 2
    ).flatten()
    a = math.e / (math.e + 1)
    assert abs(out[0] - (10 * a + 30 * (1 - a))) < 1e-4 and abs(out[1] - (20 * a + 40 * (1 - a))) < 1e-4
    # vjc.rs: an untrained VJC is the identity; a shift of 2 rows moves the map 2 rows
    h, w = 8, 5
    f = torch.arange(h, dtype=torch.float32).reshape(1, 1, h, 1).expand(1, 2, h, w).clone()
    f[:, 1] += 100
    vjc = Vjc(2, 64)
    outf, rows = vjc(f)
    assert rows.tolist() == [0.0] and torch.allclose(outf, f, atol=1e-5)
    s = shift_rows(f, torch.tensor([2.0]))
    assert torch.allclose(s[0, 0, : h - 2], f[0, 0, 2:], atol=1e-4) and s[0, 0, h - 1, 0] == 0.0
    # shapes of the whole model on the bench's inputs
    model = VoxelHound(TINY)
    image, lidar, labels, splats, margin = bench_inputs()
    with torch.no_grad():
        logits, rows = model([image], lidar, splats)
    assert tuple(logits.shape) == (1, NUM_CLASSES, 64, 64, 16), logits.shape
    inside = int((splats[0] < GRID_XY * GRID_XY).sum())
    return {
        "checks": "ok",
        "splat_points": int(splats[0].numel()),
        "splat_points_inside": inside,
        "splat_min_margin_to_cell_edge": margin,
        "logits_shape": list(logits.shape),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    ap.add_argument("--threads", type=int, default=cores, help="torch intra-op threads (default: the cores, %(default)s)")
    ap.add_argument("--steps", type=int, default=10, help="timed training steps and inference passes (default 10)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed warm-up steps / passes (default 2)")
    ap.add_argument("--params", action="store_true", help="print parameter counts as JSON and exit")
    ap.add_argument("--check", action="store_true", help="run the Rust unit tests' hand values and exit")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)

    if args.check:
        print(json.dumps(run_checks(), indent=2))
        return

    model = VoxelHound(TINY)
    trainable, running, top, by_module = check_faithful(model)
    if args.params:
        print(
            json.dumps(
                {
                    "trainable_params": trainable,
                    "by_top_level_module": top,
                    "by_submodule": by_module,
                    "bn_running_stat_values": running,
                    "burn_trainable_params_expected": BURN_TRAINABLE_PARAMS,
                    "burn_num_params_expected": BURN_NUM_PARAMS_WITH_RUNNING_STATS,
                    "burn_num_params_note": "burn's Module::num_params() also counts BatchNorm running mean/var",
                    "matches_burn": True,
                },
                indent=2,
            )
        )
        return

    image, lidar, labels, splats, _ = bench_inputs()
    load_at_start = round(os.getloadavg()[0], 2)

    # training: forward + total loss + backward + AdamW (burn's defaults but the given lr / wd)
    model.train()
    opt = torch.optim.AdamW(model.parameters(), lr=4e-4, betas=(0.9, 0.999), eps=1e-5, weight_decay=0.01)

    def train_step():
        opt.zero_grad(set_to_none=True)
        logits, _ = model([image], lidar, splats)
        loss = total_loss(logits, labels)
        loss.backward()
        opt.step()
        return loss.detach()

    train_ms, losses = [], []
    for i in range(args.warmup + args.steps):
        t0 = time.perf_counter()
        loss = train_step()
        dt = (time.perf_counter() - t0) * 1e3
        if i >= args.warmup:
            train_ms.append(dt)
        losses.append(float(loss.reshape(-1)[0]))

    # inference: a fresh model (as the burn bench inits one on the non-autodiff
    # device, where BatchNorm uses its running statistics), forward + argmax
    infer_model = VoxelHound(TINY).eval()
    infer_ms = []
    with torch.inference_mode():
        for i in range(args.warmup + args.steps):
            t0 = time.perf_counter()
            logits, _ = infer_model([image], lidar, splats)
            pred = logits.argmax(dim=1)
            dt = (time.perf_counter() - t0) * 1e3
            if i >= args.warmup:
                infer_ms.append(dt)
    assert tuple(pred.shape) == (1, 64, 64, 16)

    stats = lambda xs: {"median": statistics.median(xs), "samples": [round(x, 3) for x in xs]}
    print(
        json.dumps(
            {
                "train_step_ms": stats(train_ms),
                "inference_ms": stats(infer_ms),
                "threads": torch.get_num_threads(),
                "torch": torch.__version__,
                "loadavg_1m_at_start": load_at_start,
                "params": trainable,
                "burn_num_params_equiv": trainable + running,
                "losses": [round(x, 4) for x in losses],
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
