#!/usr/bin/env python3
"""PyTorch peer of `pam-train bench`: the cost of one DenseFusion estimator training sample on CPU.

What one sample is (DenseFusion's tools/train.py at batch 1, estimator phase):
  1. PoseNet forward in training mode (Dropout2d on, the PAMs' BatchNorms on batch statistics)
     on a 1x3xHxW crop (120x160 scaled by the config's crop scale: 120x160 for full, 48x64 for
     cpu), N points (camera frame, metres) and K = 13 classes, object 0;
  2. the estimator loss of loss.py (refine = False, asymmetric object: ADD): per hypothesis i,
     D_i = mean_j |R_i m_j + p_i + t_i - y_j| over M model points, loss = mean_i(D_i c_i -
     w log c_i) with w = 0.015, and its side outputs (the distance at argmax c read back with
     .item(), new_points / new_target in the best hypothesis' frame);
  3. loss.backward(), gradients summed over samples;
  4. every 8 samples, Adam (lr 1e-4, default betas) step and zero_grad.
The sample (1-3) and the optimizer step (4) are timed separately; a sample costs the median of
the samples plus the median step divided by 8 (the step amortised over its 8 samples).
Warm-up `--warmup` samples (default 8: one full accumulation cycle, so Adam's moments exist),
then `--repeats` timed samples.

Networks: infer/bench/torch_peer.py's, parameter for parameter the Rust ones; `--pam base` is
DenseFusion's PoseNet (PoseNetConfig::densefusion), `--pam pam` Layout A with r = 16
(PoseNetConfig::new / ::cpu). Random weights and inputs, seeded.

Usage (needs torch and numpy):
  python3 train/bench/torch_peer_train.py --config full,cpu --pam base,pam --points 500 \
      --repeats 16 [--threads 2] [--json]
--json prints a list of {config, pam, points, crop, ms_per_sample, threads, torch_version};
crop is the crop before the config's scale, as in `pam-infer bench`.
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

# No __pycache__ left in infer/bench, which git does not ignore.
sys.dont_write_bytecode = True
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "infer" / "bench"))
import torch_peer as peer  # noqa: E402  (the shared network definitions)

# tools/train.py's hyperparameters for the estimator phase.
LEARNING_RATE = 1e-4
CONFIDENCE_WEIGHT = 0.015
SAMPLES_PER_STEP = 8
MODEL_POINTS = 500

PAM_CHOICES = {"base": False, "pam": True}

# Rust's counts (trainable_params) where known exactly, K = 13.
EXPECTED_PARAMS = {("full", "base"): 21_440_800, ("full", "pam"): 21_793_514}


def estimator_loss(pred_r, pred_t, pred_c, target, model_points, points, w):
    """loss.py's loss_calculation for refine = False and an asymmetric object, written as there:
    the model points and targets repeated per hypothesis, one bmm for all N x M predictions.
    Returns (loss, dis at argmax c, new_points, new_target)."""
    bs, num_p, _ = pred_c.shape
    m = model_points.shape[1]
    q = pred_r / torch.norm(pred_r, dim=2).view(bs, num_p, 1)
    w_, x, y, z = q[:, :, 0], q[:, :, 1], q[:, :, 2], q[:, :, 3]
    base = torch.stack([
        1.0 - 2.0 * (y ** 2 + z ** 2), 2.0 * x * y - 2.0 * w_ * z, 2.0 * w_ * y + 2.0 * x * z,
        2.0 * x * y + 2.0 * z * w_, 1.0 - 2.0 * (x ** 2 + z ** 2), -2.0 * w_ * x + 2.0 * y * z,
        -2.0 * w_ * y + 2.0 * x * z, 2.0 * w_ * x + 2.0 * y * z, 1.0 - 2.0 * (x ** 2 + y ** 2),
    ], dim=2).contiguous().view(bs * num_p, 3, 3)
    ori_base = base
    base = base.transpose(2, 1).contiguous()
    model_points = model_points.view(bs, 1, m, 3).repeat(1, num_p, 1, 1).view(bs * num_p, m, 3)
    target = target.view(bs, 1, m, 3).repeat(1, num_p, 1, 1).view(bs * num_p, m, 3)
    ori_target = target
    pred_t = pred_t.contiguous().view(bs * num_p, 1, 3)
    points = points.contiguous().view(bs * num_p, 1, 3)
    pred_c = pred_c.contiguous().view(bs * num_p)

    pred = torch.add(torch.bmm(model_points, base), points + pred_t)
    dis = torch.mean(torch.norm(pred - target, dim=2), dim=1)
    loss = torch.mean(dis * pred_c - w * torch.log(pred_c), dim=0)

    best = int(torch.argmax(pred_c.view(bs, num_p)[0]))
    t = pred_t[best] + points[best]
    r_best = ori_base[best].view(1, 3, 3)
    new_points = torch.bmm(points.view(1, bs * num_p, 3) - t, r_best)
    new_target = torch.bmm(ori_target[0].view(1, m, 3) - t, r_best)
    return loss, dis[best], new_points.detach(), new_target.detach()


def random_rotation(rng):
    q = rng.normal(size=4)
    return peer.quat_to_matrix(q / np.linalg.norm(q))


def make_sample(cfg, n, crop_hw, seed):
    """The inference peer's inputs (cloud, choose, image) plus DenseFusion's model points and
    target: M points of a 10 cm cube in the object frame and their image under a seeded pose
    80 cm in front of the camera, metres."""
    x = peer.make_inputs(cfg, n, crop_hw, seed)
    rng = np.random.default_rng(seed + 1)
    model = rng.uniform(-0.05, 0.05, (MODEL_POINTS, 3))
    r_gt, t_gt = random_rotation(rng), np.array([0.0, 0.0, 0.8])
    target = model @ r_gt.T + t_gt
    x["model_points"] = torch.from_numpy(model.astype(np.float32)).unsqueeze(0)
    x["target"] = torch.from_numpy(target.astype(np.float32)).unsqueeze(0)
    return x


def train_sample(est, x):
    pred_r, pred_t, pred_c, _emb = est(x["image"], x["points"], x["choose"], x["obj"])
    loss, dis, _new_points, _new_target = estimator_loss(
        pred_r, pred_t, pred_c, x["target"], x["model_points"], x["points"], CONFIDENCE_WEIGHT)
    loss.backward()
    return dis.item()


def optimizer_step(optimizer):
    optimizer.step()
    optimizer.zero_grad()


def bench_one(size, pam, n, args):
    cfg = peer.CONFIGS[size]
    torch.manual_seed(args.seed)
    est = peer.PoseNet(cfg, args.num_objects, pam=PAM_CHOICES[pam]).train()
    optimizer = torch.optim.Adam(est.parameters(), lr=LEARNING_RATE)
    x = make_sample(cfg, n, args.crop, args.seed)
    params = peer.trainable_params(est)
    expected = EXPECTED_PARAMS.get((size, pam)) if args.num_objects == 13 else None
    check = ""
    if expected is not None:
        check = " (= Rust's)" if params == expected else f" (MISMATCH: Rust has {expected:,})"
    print(f"{size} {pam}: estimator {params:,} params{check}", file=sys.stderr)

    sample_ms, step_ms = [], []
    count = 0
    for i in range(args.warmup + max(args.repeats, 1)):
        timed = i >= args.warmup
        start = time.perf_counter()
        train_sample(est, x)
        if timed:
            sample_ms.append((time.perf_counter() - start) * 1e3)
        count += 1
        if count % SAMPLES_PER_STEP == 0:
            start = time.perf_counter()
            optimizer_step(optimizer)
            if timed:
                step_ms.append((time.perf_counter() - start) * 1e3)
    if not step_ms:
        # Fewer timed samples than a cycle: the step still has to be paid for.
        start = time.perf_counter()
        optimizer_step(optimizer)
        step_ms.append((time.perf_counter() - start) * 1e3)
    sample = statistics.median(sample_ms)
    step = statistics.median(step_ms)
    input_hw = tuple(x["image"].shape[2:])
    print(f"{size} {pam}: sample {sample:.1f} ms (min {min(sample_ms):.1f}, max "
          f"{max(sample_ms):.1f}, {len(sample_ms)} samples), Adam step {step:.1f} ms "
          f"({len(step_ms)} steps), network input {input_hw[0]}x{input_hw[1]}", file=sys.stderr)
    return dict(
        config=size,
        pam=pam,
        points=n,
        crop=list(args.crop),
        ms_per_sample=sample + step / SAMPLES_PER_STEP,
        threads=torch.get_num_threads(),
        torch_version=torch.__version__,
    ), dict(input_hw=input_hw, sample_ms=sample, step_ms=step, params=params)


def to_table(rows):
    s = (f"torch {torch.__version__} cpu, {torch.get_num_threads()} threads, pointwise "
         f"{peer.POINTWISE_MODE}; forward + loss + backward per sample, Adam every "
         f"{SAMPLES_PER_STEP} samples amortised\n\n"
         "| config | PAM | points | crop (network input) | ms/sample | of which Adam/8 | params |\n"
         "|---|---|---|---|---|---|---|\n")
    for r, extra in rows:
        h, w = extra["input_hw"]
        s += (f"| {r['config']} | {r['pam']} | {r['points']} | {r['crop'][0]}x{r['crop'][1]} "
              f"({h}x{w}) | {r['ms_per_sample']:.1f} | "
              f"{extra['step_ms'] / SAMPLES_PER_STEP:.1f} | {extra['params'] / 1e6:.2f} M |\n")
    return s


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    csv = lambda s: [v for v in s.split(",") if v]
    p.add_argument("--config", type=csv, default=["full", "cpu"])
    p.add_argument("--pam", type=csv, default=["base", "pam"])
    p.add_argument("--points", type=lambda s: [int(v) for v in csv(s)], default=[500])
    p.add_argument("--crop", type=int, nargs=2, default=[120, 160], metavar=("H", "W"),
                   help="crop before the config's crop scale (pixels)")
    p.add_argument("--repeats", type=int, default=16, help="timed samples (median)")
    p.add_argument("--warmup", type=int, default=SAMPLES_PER_STEP)
    p.add_argument("--num-objects", type=int, default=13)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--pointwise", choices=["conv1d", "matmul"], default="conv1d",
                   help="1x1 point convs as DenseFusion's nn.Conv1d (default) or one matmul "
                        "(as the Rust Pointwise)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    for c in args.config:
        if c not in peer.CONFIGS:
            p.error(f"--config {c!r}: expected full or cpu")
    for v in args.pam:
        if v not in PAM_CHOICES:
            p.error(f"--pam {v!r}: expected base or pam")
    if any(n < 1 for n in args.points):
        p.error("--points: expected positive counts")
    peer.POINTWISE_MODE = args.pointwise
    torch.set_num_threads(args.threads)
    rows = [bench_one(size, pam, n, args)
            for size in args.config for pam in args.pam for n in args.points]
    if args.json:
        print(json.dumps([r for r, _ in rows]))
    else:
        print(to_table(rows), end="")


if __name__ == "__main__":
    main()
