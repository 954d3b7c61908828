#!/usr/bin/env python3
"""PyTorch peer of `pam-infer bench`: the same networks, inputs and timing protocol in PyTorch.

What is timed, per object (as in infer/src/bench.rs, `one_object`):
  1. PoseNet forward on a 1x3xHxW crop (120x160 scaled by the config's crop scale), N points:
     colour encoder (DenseFusion's dilated ResNet-18 without BatchNorm + PSP decoder), gather of
     the per-pixel embedding at the N chosen pixels, dense fusion (PoseNetFeat), the three heads
     (rotation, translation, confidence) and the selection of the object's rows;
  2. the outputs read back to the host, argmax of the confidence, the pose p_i* + t_i*;
  3. `--iterations` (2) refinement steps of PoseRefineNet, each with the cloud moved into the
     current pose's object frame on the host, the correction read back and composed on the host.
Warm-up 2 objects, then `--repeats` timed objects; median, min and max are reported.

Networks (random weights, seeded; eval mode, torch.no_grad()):
  full: DenseFusion's widths with PAM (Layout A: after conv5 of the fusion and after conv1/2/3
        of each of the three heads; r = 16; CAP without BN), refiner without PAM.
  cpu:  PoseNetConfig::cpu: encoder width 32, psp_out 256, up [64, 32, 32], no unused classifier,
        fusion 32/64/256/512, heads [160, 64, 32], crop scale 0.4; its matching refiner
        (heads [256, 64]).

Parameter counts must equal the Rust ones (`trainable_params`): full estimator 21,793,514 and
refiner 1,934,107 for K = 13.

Usage (needs `pip install torch numpy`):
  python3 infer/bench/torch_peer.py --points 500,1000 --config full,cpu \
      --repeats 15 [--json]
"""

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

# --------------------------------------------------------------------------------------------
# Configurations (mirroring PoseNetConfig::new / ::cpu and matching_refiner)
# --------------------------------------------------------------------------------------------

CONFIGS = {
    "full": dict(
        width=64, psp_out=1024, up=(256, 64, 64), embedding=32, unused_classifier=True,
        fusion=(64, 128, 512, 1024), head=(640, 256, 128), refine_head=(512, 128),
        crop_scale=1.0,
    ),
    "cpu": dict(
        width=32, psp_out=256, up=(64, 32, 32), embedding=32, unused_classifier=False,
        fusion=(32, 64, 256, 512), head=(160, 64, 32), refine_head=(256, 64),
        crop_scale=0.4,
    ),
}

# Rust's counts (trainable_params) where known exactly, K = 13.
EXPECTED_PARAMS = {"full": (21_793_514, 1_934_107)}

PAM_REDUCTION = 16
PAM_GEOMETRIC_LAYERS = 3
# Layout A.
FUSION_PAM_CONV5 = True
HEAD_PAMS = (True, True, True)

# How a 1x1 conv over points is computed: "conv1d" (DenseFusion's nn.Conv1d(k=1)) or "matmul"
# (one GEMM, like the Rust `Pointwise`). Set from the command line.
POINTWISE_MODE = "conv1d"


# --------------------------------------------------------------------------------------------
# Building blocks
# --------------------------------------------------------------------------------------------

class Pointwise(nn.Conv1d):
    """DenseFusion's Conv1d(c_in, c_out, 1) with bias; PyTorch's default init."""

    def __init__(self, c_in, c_out):
        super().__init__(c_in, c_out, 1)

    def forward(self, x):
        if POINTWISE_MODE == "matmul":
            return torch.matmul(self.weight[:, :, 0], x) + self.bias[:, None]
        return super().forward(x)


def he_normal_(conv):
    k = conv.kernel_size[0] * conv.kernel_size[1] * conv.out_channels
    conv.weight.data.normal_(0.0, math.sqrt(2.0 / k))


def conv3x3(c_in, c_out, stride=1, dilation=1):
    return nn.Conv2d(c_in, c_out, 3, stride=stride, padding=dilation, dilation=dilation,
                     bias=False)


class BasicBlock(nn.Module):
    """conv3x3 -> ReLU -> conv3x3 -> (+ identity or 1x1 downsample) -> ReLU; no BatchNorm."""

    def __init__(self, c_in, c_out, stride=1, dilation=1):
        super().__init__()
        self.conv1 = conv3x3(c_in, c_out, stride, dilation)
        self.conv2 = conv3x3(c_out, c_out, 1, dilation)
        self.downsample = None
        if stride != 1 or c_in != c_out:
            self.downsample = nn.Conv2d(c_in, c_out, 1, stride=stride, bias=False)

    def forward(self, x):
        out = self.conv2(F.relu(self.conv1(x)))
        residual = x if self.downsample is None else self.downsample(x)
        return F.relu(out + residual)


class DilatedResNet18(nn.Module):
    """DenseFusion's extractors.py ResNet-18: no BN, output stride 8, only the second block of
    layers 3 and 4 dilated (2 and 4)."""

    def __init__(self, width):
        super().__init__()
        w1, w2, w3, w4 = width, 2 * width, 4 * width, 8 * width
        self.conv1 = nn.Conv2d(3, w1, 7, stride=2, padding=3, bias=False)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        self.layer1 = nn.Sequential(BasicBlock(w1, w1), BasicBlock(w1, w1))
        self.layer2 = nn.Sequential(BasicBlock(w1, w2, stride=2), BasicBlock(w2, w2))
        self.layer3 = nn.Sequential(BasicBlock(w2, w3), BasicBlock(w3, w3, dilation=2))
        self.layer4 = nn.Sequential(BasicBlock(w3, w4), BasicBlock(w4, w4, dilation=4))
        self.c_out = w4
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                he_normal_(m)

    def forward(self, x):
        x = self.maxpool(F.relu(self.conv1(x)))
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


PSP_SIZES = (1, 2, 3, 6)


class PSPModule(nn.Module):
    def __init__(self, c, c_out):
        super().__init__()
        self.stages = nn.ModuleList(
            [nn.Sequential(nn.AdaptiveAvgPool2d((s, s)), nn.Conv2d(c, c, 1, bias=False))
             for s in PSP_SIZES])
        self.bottleneck = nn.Conv2d(c * (len(PSP_SIZES) + 1), c_out, 1)

    def forward(self, feats):
        h, w = feats.shape[2], feats.shape[3]
        priors = [F.interpolate(stage(feats), size=(h, w), mode="bilinear", align_corners=False)
                  for stage in self.stages]
        priors.append(feats)
        return F.relu(self.bottleneck(torch.cat(priors, 1)))


class PSPUpsample(nn.Module):
    """Bilinear x2 (align_corners = True), conv3x3, PReLU (one parameter)."""

    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.act = nn.PReLU()

    def forward(self, x):
        h, w = x.shape[2], x.shape[3]
        x = F.interpolate(x, size=(2 * h, 2 * w), mode="bilinear", align_corners=True)
        return self.act(self.conv(x))


class PSPNet(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.feats = DilatedResNet18(cfg["width"])
        c = self.feats.c_out
        u1, u2, u3 = cfg["up"]
        self.psp = PSPModule(c, cfg["psp_out"])
        self.drop_1 = nn.Dropout2d(0.3)
        self.up_1 = PSPUpsample(cfg["psp_out"], u1)
        self.up_2 = PSPUpsample(u1, u2)
        self.up_3 = PSPUpsample(u2, u3)
        self.drop_2 = nn.Dropout2d(0.15)
        self.final = nn.Sequential(nn.Conv2d(u3, cfg["embedding"], 1), nn.LogSoftmax(dim=1))
        if cfg["unused_classifier"]:
            # Defined and never called, as in DenseFusion (its parameters count).
            self.classifier = nn.Sequential(nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 21))

    def forward(self, x):
        p = self.drop_1(self.psp(self.feats(x)))
        p = self.drop_2(self.up_1(p))
        p = self.drop_2(self.up_2(p))
        p = self.up_3(p)
        return self.final(p)


class ChannelAttention(nn.Module):
    """CAP: Linear C -> C/r, ReLU, Linear -> C on the mean over points; no BN."""

    def __init__(self, c, h):
        super().__init__()
        self.fc1 = nn.Linear(c, h)
        self.fc2 = nn.Linear(h, c)

    def forward(self, x):
        return self.fc2(F.relu(self.fc1(x.mean(2)))).unsqueeze(2)


class GeometricAttention(nn.Module):
    """GAP: conv1x1 C -> C/r + BN + ReLU, 3x (conv1x1 + BN + ReLU), conv1x1 -> 1."""

    def __init__(self, c, h, layers=PAM_GEOMETRIC_LAYERS):
        super().__init__()
        self.reduce = Pointwise(c, h)
        self.reduce_norm = nn.BatchNorm1d(h)
        self.hidden = nn.ModuleList([Pointwise(h, h) for _ in range(layers)])
        self.hidden_norm = nn.ModuleList([nn.BatchNorm1d(h) for _ in range(layers)])
        self.out = Pointwise(h, 1)

    def forward(self, x):
        a = F.relu(self.reduce_norm(self.reduce(x)))
        for conv, norm in zip(self.hidden, self.hidden_norm):
            a = F.relu(norm(conv(a)))
        return self.out(a)


class PAM(nn.Module):
    """F + F * sigmoid(A_C + A_G)."""

    def __init__(self, c, r=PAM_REDUCTION):
        super().__init__()
        h = max(c // max(r, 1), 1)
        self.channel = ChannelAttention(c, h)
        self.geometric = GeometricAttention(c, h)

    def forward(self, x):
        return x + x * torch.sigmoid(self.channel(x) + self.geometric(x))


class PoseNetFeat(nn.Module):
    """DenseFusion's PoseNetFeat (estimator) / PoseRefineNetFeat (refiner = True)."""

    def __init__(self, fusion, embedding, refiner, pam_conv5):
        super().__init__()
        c1, c2, c5, c6 = fusion
        self.conv1 = Pointwise(3, c1)
        self.e_conv1 = Pointwise(embedding, c1)
        self.conv2 = Pointwise(c1, c2)
        self.e_conv2 = Pointwise(c1, c2)
        self.conv5 = Pointwise(2 * c1 + 2 * c2 if refiner else 2 * c2, c5)
        self.conv6 = Pointwise(c5, c6)
        self.pam_conv5 = PAM(c5) if pam_conv5 else None

    def _point_stages(self, x, emb):
        x1 = F.relu(self.conv1(x))
        e1 = F.relu(self.e_conv1(emb))
        x2 = F.relu(self.conv2(x1))
        e2 = F.relu(self.e_conv2(e1))
        return torch.cat([x1, e1], 1), torch.cat([x2, e2], 1)

    def _global(self, x):
        x = F.relu(self.conv5(x))
        if self.pam_conv5 is not None:
            x = self.pam_conv5(x)
        x = F.relu(self.conv6(x))
        return x.mean(2, keepdim=True)

    def forward(self, x, emb):
        n = x.shape[2]
        pf1, pf2 = self._point_stages(x, emb)
        g = self._global(pf2)
        return torch.cat([pf1, pf2, g.expand(-1, -1, n)], 1)

    def forward_global(self, x, emb):
        pf1, pf2 = self._point_stages(x, emb)
        g = self._global(torch.cat([pf1, pf2], 1))
        return g.flatten(1)


class Head(nn.Module):
    def __init__(self, c_in, widths, c_out, pams):
        super().__init__()
        w1, w2, w3 = widths
        self.conv1 = Pointwise(c_in, w1)
        self.conv2 = Pointwise(w1, w2)
        self.conv3 = Pointwise(w2, w3)
        self.conv4 = Pointwise(w3, c_out)
        self.pam1 = PAM(w1) if pams[0] else None
        self.pam2 = PAM(w2) if pams[1] else None
        self.pam3 = PAM(w3) if pams[2] else None

    def forward(self, x):
        for conv, pam in ((self.conv1, self.pam1), (self.conv2, self.pam2),
                          (self.conv3, self.pam3)):
            x = F.relu(conv(x))
            if pam is not None:
                x = pam(x)
        return self.conv4(x)


def select_object(x, obj, k):
    """[B, K * per, N] -> object obj[b]'s rows, transposed to [B, N, per]."""
    b, c, n = x.shape
    per = c // k
    index = obj.view(b, 1, 1, 1).expand(b, 1, per, n)
    return x.view(b, k, per, n).gather(1, index).view(b, per, n).transpose(1, 2)


class PoseNet(nn.Module):
    """pam = True: Layout A (PoseNetConfig::new / ::cpu); False: DenseFusion's PoseNet
    (PoseNetConfig::densefusion), no attention."""

    def __init__(self, cfg, num_objects, pam=True):
        super().__init__()
        self.k = num_objects
        self.cnn = PSPNet(cfg)
        self.feat = PoseNetFeat(cfg["fusion"], cfg["embedding"], False, pam and FUSION_PAM_CONV5)
        c1, c2, _, c6 = cfg["fusion"]
        c_in = 2 * c1 + 2 * c2 + c6
        head_pams = HEAD_PAMS if pam else (False,) * len(HEAD_PAMS)
        self.head_r = Head(c_in, cfg["head"], 4 * num_objects, head_pams)
        self.head_t = Head(c_in, cfg["head"], 3 * num_objects, head_pams)
        self.head_c = Head(c_in, cfg["head"], 1 * num_objects, head_pams)

    def forward(self, img, x, choose, obj):
        out_img = self.cnn(img)
        b, e, h, w = out_img.shape
        n = choose.shape[1]
        emb = out_img.view(b, e, h * w).gather(2, choose.view(b, 1, n).expand(b, e, n))
        feat = self.feat(x.transpose(1, 2), emb)
        rx = select_object(self.head_r(feat), obj, self.k)
        tx = select_object(self.head_t(feat), obj, self.k)
        cx = select_object(torch.sigmoid(self.head_c(feat)), obj, self.k)
        return rx, tx, cx, emb.detach()


class RefineHead(nn.Module):
    def __init__(self, c_in, widths, c_out):
        super().__init__()
        self.fc1 = nn.Linear(c_in, widths[0])
        self.fc2 = nn.Linear(widths[0], widths[1])
        self.fc3 = nn.Linear(widths[1], c_out)

    def forward(self, x):
        return self.fc3(F.relu(self.fc2(F.relu(self.fc1(x)))))


class PoseRefineNet(nn.Module):
    def __init__(self, cfg, num_objects):
        super().__init__()
        self.k = num_objects
        self.feat = PoseNetFeat(cfg["fusion"], cfg["embedding"], True, False)
        c6 = cfg["fusion"][3]
        self.head_r = RefineHead(c6, cfg["refine_head"], 4 * num_objects)
        self.head_t = RefineHead(c6, cfg["refine_head"], 3 * num_objects)

    def forward(self, x, emb, obj):
        g = self.feat.forward_global(x.transpose(1, 2), emb)
        b = g.shape[0]
        r = self.head_r(g).view(b, self.k, 4)
        t = self.head_t(g).view(b, self.k, 3)
        idx = torch.arange(b)
        return r[idx, obj], t[idx, obj]


def trainable_params(module):
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


# --------------------------------------------------------------------------------------------
# Host-side pose maths (poses.rs / scenes quaternion.rs), float64
# --------------------------------------------------------------------------------------------

def quat_to_matrix(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_matrix(m):
    """Gohlke's quaternion_from_matrix(M, isprecise=True), w >= 0."""
    trace = m[0, 0] + m[1, 1] + m[2, 2] + 1.0
    if trace > 1.0:
        t = trace
        q = np.array([t, m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    else:
        i, j, k = 0, 1, 2
        if m[1, 1] > m[0, 0]:
            i, j, k = 1, 2, 0
        if m[2, 2] > m[i, i]:
            i, j, k = 2, 0, 1
        t = m[i, i] - (m[j, j] + m[k, k]) + 1.0
        v = np.zeros(4)
        v[i] = t
        v[j] = m[i, j] + m[j, i]
        v[k] = m[k, i] + m[i, k]
        v[3] = m[k, j] - m[j, k]
        q = np.array([v[3], v[0], v[1], v[2]])
    q = q * (0.5 / math.sqrt(t))
    return -q if q[0] < 0 else q


def best_hypothesis(rx, tx, cx, cloud):
    """Reads the outputs back; the first argmax of the confidence; (q, p_i* + t_i*)."""
    conf = cx[0].reshape(-1).numpy()
    rot = rx[0].numpy()
    tra = tx[0].numpy()
    best = int(np.argmax(conf))
    q = rot[best].astype(np.float64)
    q = q / np.linalg.norm(q)
    t = cloud[best].astype(np.float64) + tra[best].astype(np.float64)
    return q, t


def refine(refiner, cloud, emb, obj, q, t, iterations):
    cloud64 = cloud.astype(np.float64)
    for _ in range(iterations):
        r = quat_to_matrix(q)
        moved = ((cloud64 - t) @ r).astype(np.float32)  # R^T (p - t), per row
        points = torch.from_numpy(moved).unsqueeze(0)
        q2, t2 = refiner(points, emb, obj)
        q2 = q2[0].numpy().astype(np.float64)
        t2 = t2[0].numpy().astype(np.float64)
        m1 = np.eye(4)
        m1[:3, :3] = r
        m1[:3, 3] = t
        m2 = np.eye(4)
        m2[:3, :3] = quat_to_matrix(q2 / np.linalg.norm(q2))
        m2[:3, 3] = t2
        m = m1 @ m2
        q = quat_from_matrix(m[:3, :3])
        t = m[:3, 3].copy()
    return q, t


# --------------------------------------------------------------------------------------------
# The bench
# --------------------------------------------------------------------------------------------

def make_inputs(cfg, n, crop_hw, seed):
    h = round(crop_hw[0] * cfg["crop_scale"])
    w = round(crop_hw[1] * cfg["crop_scale"])
    rng = np.random.default_rng(seed)
    cloud = np.stack([
        rng.uniform(-0.05, 0.05, n),
        rng.uniform(-0.05, 0.05, n),
        rng.uniform(0.75, 0.85, n),
    ], axis=1).astype(np.float32)
    choose = np.sort(rng.integers(0, h * w, n)).astype(np.int64)
    g = torch.Generator().manual_seed(seed)
    image = torch.randn(1, 3, h, w, generator=g) * 500.0
    return dict(
        image=image,
        points=torch.from_numpy(cloud).unsqueeze(0),
        cloud=cloud,
        choose=torch.from_numpy(choose).unsqueeze(0),
        obj=torch.zeros(1, dtype=torch.long),
    )


def one_object(est, refiner, x, iterations):
    rx, tx, cx, emb = est(x["image"], x["points"], x["choose"], x["obj"])
    q, t = best_hypothesis(rx, tx, cx, x["cloud"])
    q, t = refine(refiner, x["cloud"], emb, x["obj"], q, t, iterations)
    return t[2]


def run_bench(args):
    results = []
    for size in args.config:
        cfg = CONFIGS[size]
        for n in args.points:
            torch.manual_seed(args.seed)
            est = PoseNet(cfg, args.num_objects).eval()
            refiner = PoseRefineNet(cfg, args.num_objects).eval()
            x = make_inputs(cfg, n, args.crop, args.seed)
            est_params, ref_params = trainable_params(est), trainable_params(refiner)
            expected = EXPECTED_PARAMS.get(size) if args.num_objects == 13 else None
            check = ""
            if expected is not None:
                ok = (est_params, ref_params) == expected
                check = (" (= Rust's)" if ok else
                         f" (MISMATCH: Rust has {expected[0]:,} + {expected[1]:,})")
            print(f"{size}: estimator {est_params:,} params, refiner {ref_params:,} params"
                  f"{check}", file=sys.stderr)
            with torch.no_grad():
                for _ in range(args.warmup):
                    one_object(est, refiner, x, args.iterations)
                times = []
                for _ in range(max(args.repeats, 1)):
                    start = time.perf_counter()
                    one_object(est, refiner, x, args.iterations)
                    times.append((time.perf_counter() - start) * 1e3)
            times.sort()
            results.append(dict(
                config=size,
                points=n,
                crop_hw=list(args.crop),
                refine_iterations=args.iterations,
                ms_per_object=times[len(times) // 2],
                ms_min=times[0],
                ms_max=times[-1],
                estimator_params=est_params,
                refiner_params=ref_params,
            ))
    return dict(
        ms_per_object=results[0]["ms_per_object"] if results else 0.0,
        backend=f"torch {torch.__version__} cpu, pointwise {POINTWISE_MODE}",
        threads=torch.get_num_threads(),
        results=results,
    )


def to_table(report):
    s = (f"backend {report['backend']}, {report['threads']} threads; estimator + refinement "
         "iterations, per object\n\n"
         "| config | points | crop | iterations | ms/object (median) | min | max | "
         "params (est. + ref.) |\n|---|---|---|---|---|---|---|---|\n")
    for r in report["results"]:
        s += (f"| {r['config'].capitalize()} | {r['points']} | {r['crop_hw'][0]}x{r['crop_hw'][1]}"
              f" | {r['refine_iterations']} | {r['ms_per_object']:.1f} | {r['ms_min']:.1f} | "
              f"{r['ms_max']:.1f} | {r['estimator_params'] / 1e6:.2f} M + "
              f"{r['refiner_params'] / 1e6:.2f} M |\n")
    return s


def main():
    global POINTWISE_MODE
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    csv_ints = lambda s: [int(v) for v in s.split(",") if v]
    p.add_argument("--points", type=csv_ints, default=[500, 1000])
    p.add_argument("--crop", type=int, nargs=2, default=[120, 160], metavar=("H", "W"))
    p.add_argument("--config", type=lambda s: [v for v in s.split(",") if v],
                   default=["full", "cpu"])
    p.add_argument("--iterations", type=int, default=2)
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--num-objects", type=int, default=13)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--pointwise", choices=["conv1d", "matmul"], default="conv1d",
                   help="1x1 point convs as DenseFusion's nn.Conv1d (default) or one matmul "
                        "(as the Rust Pointwise)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    for c in args.config:
        if c not in CONFIGS:
            p.error(f"--config {c!r}: expected full or cpu")
    POINTWISE_MODE = args.pointwise
    torch.set_num_threads(args.threads)
    report = run_bench(args)
    if args.json:
        print(json.dumps(report))
    else:
        print(to_table(report), end="")


if __name__ == "__main__":
    main()
