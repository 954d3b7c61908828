#!/usr/bin/env python3
"""pam-render's path tracer against Mitsuba 3 on one exported frame.

Run by developers, not by CI (it needs Mitsuba 3 and LLVM 19; see README.md beside it):

    python3 render/reference/mitsuba_check.py --preset ycbv_pbr --models DIR --out OUT

Steps:
 1. `pam-render export-mitsuba` writes the frame as a Mitsuba scene and renders it itself at
    --spp samples (pam.exr, with its wall time), plus the instance image.
 2. The exported camera is checked: Mitsuba's ray through each of a few pixel centres must
    land on that pixel centre in the OpenCV camera, up to what square pixels allow.
 3. Mitsuba (llvm_ad_rgb) renders the frame at --spp (timed after a warm-up) and at
    --ref-spp (the reference).
 4. Reported: each object's mean linear radiance in pam and in Mitsuba (over its visible
    mask) and their relative difference, the same over the whole image, and relMSE against
    the reference, mean((x - ref)^2 / (ref^2 + 0.01)), for pam and Mitsuba at --spp and for
    pam at the samples it renders in Mitsuba's time (equal time).

--lambert exports every surface Lambertian, the materials both renderers model identically
(Mitsuba's principled BSDF is Disney's, pam's is glTF's): that run checks the light
transport; the default run shows what the BSDF models' difference adds.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"  # Debian's libllvm19 package


def run_export(args, out, spp):
    cmd = [
        args.pam, "export-mitsuba", "--preset", args.preset, "--seed", str(args.seed),
        "--scene", str(args.scene), "--view", str(args.view), "--out", out,
        "--spp", str(args.ref_spp), "--render-spp", str(spp), "--threads", str(args.threads),
    ]
    if args.models:
        cmd += ["--models", args.models]
    if args.lambert:
        cmd.append("--lambert")
    subprocess.run(cmd, check=True)
    with open(os.path.join(out, "frame.json")) as f:
        return json.load(f)


def read_exr(mi, path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def check_camera(mi, scene, camera):
    """The worst distance, in pixels, between a pixel centre and where Mitsuba's ray through
    it lands in the exported OpenCV camera (whose fy is fx, as Mitsuba's pixels are square),
    and the bound rounding allows."""
    sensor = scene.sensors()[0]
    w, h = camera["width"], camera["height"]
    r = np.array(camera["camera_to_world"])[:3, :3]
    worst = 0.0
    for u, v in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1), (w // 3, h // 2)]:
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f((u + 0.5) / w, (v + 0.5) / h),
                                   mi.Point2f(0.5, 0.5))
        d = r.T @ np.array(ray.d).reshape(-1)[:3]
        pu = camera["fx"] * d[0] / d[2] + camera["cx"]
        pv = camera["fy"] * d[1] / d[2] + camera["cy"]
        worst = max(worst, float(np.hypot(pu - u, pv - v)))
    bound = abs(camera["fy"] / camera["fx"] - 1.0) * h / 2 + 2e-3
    return worst, bound


def mitsuba_render(mi, scene, spp, seed):
    t = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=seed)
    img = np.array(img, dtype=np.float64)[..., :3]
    return img, time.perf_counter() - t


def rel_mse(x, ref):
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + 1e-2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pam", default="target/release/pam-render")
    ap.add_argument("--preset", default="ycbv_pbr")
    ap.add_argument("--models")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scene", type=int, default=0)
    ap.add_argument("--view", type=int, default=0)
    ap.add_argument("--spp", type=int, default=1024, help="pam's and Mitsuba's samples")
    ap.add_argument("--ref-spp", type=int, default=4096, help="the reference's samples")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--lambert", action="store_true")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(LLVM):
        os.environ["DRJIT_LIBLLVM_PATH"] = LLVM
    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(args.threads)

    frame = run_export(args, args.out, args.spp)
    scene = mi.load_file(os.path.join(args.out, "scene.xml"))
    err, bound = check_camera(mi, scene, frame["camera"])
    print(f"camera: Mitsuba's rays land within {err:.3f} px of the pixel centres "
          f"(square pixels allow {bound:.3f})")
    if err > bound:
        sys.exit("the exported camera does not reproduce the OpenCV rays")

    pam = read_exr(mi, os.path.join(args.out, "pam.exr"))
    ids = np.array(mi.Bitmap(os.path.join(args.out, "instance.png")), dtype=np.int64)
    ids = ids.reshape(ids.shape[0], ids.shape[1], -1)[..., 0]
    mitsuba_render(mi, scene, 1, 1)  # JIT warm-up
    mts, t_mts = mitsuba_render(mi, scene, args.spp, 2)
    ref_path = os.path.join(args.out, f"mitsuba_{args.ref_spp}.npy")
    if os.path.exists(ref_path):
        ref = np.load(ref_path)
    else:
        ref, _ = mitsuba_render(mi, scene, args.ref_spp, 3)
        np.save(ref_path, ref)
    t_pam = frame["render_s"]

    spp_eq = max(1, int(args.spp * t_mts / t_pam))
    eq_dir = os.path.join(args.out, "equal_time")
    eq_frame = run_export(args, eq_dir, spp_eq)
    pam_eq = read_exr(mi, os.path.join(eq_dir, "pam.exr"))

    rows = []
    for inst in frame["instances"]:
        if inst["kind"] != "target":
            continue
        m = ids == inst["index"] + 1
        if m.sum() < 50:
            continue
        a, b = pam[m].mean(), ref[m].mean()
        rows.append({"name": inst["name"], "pixels": int(m.sum()), "pam": a, "mitsuba": b,
                     "rel_diff": a / b - 1.0})
    image = {"pam": pam.mean(), "mitsuba": ref.mean(), "rel_diff": pam.mean() / ref.mean() - 1}
    report = {
        "preset": args.preset, "lambert": args.lambert, "spp": args.spp,
        "ref_spp": args.ref_spp, "threads": args.threads,
        "pam_s": t_pam, "mitsuba_s": t_mts, "pam_spp_at_mitsuba_time": spp_eq,
        "pam_s_equal_time": eq_frame["render_s"],
        "relmse_pam": rel_mse(pam, ref), "relmse_mitsuba": rel_mse(mts, ref),
        "relmse_pam_equal_time": rel_mse(pam_eq, ref),
        "objects": rows, "image": image,
    }
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump(report, f, indent=1)
    print(f"{'object':28} {'pixels':>7} {'pam':>9} {'mitsuba':>9} {'diff':>7}")
    for r in rows:
        print(f"{r['name']:28} {r['pixels']:7d} {r['pam']:9.5f} {r['mitsuba']:9.5f} "
              f"{100 * r['rel_diff']:+6.2f}%")
    print(f"{'whole image':28} {pam.size // 3:7d} {image['pam']:9.5f} {image['mitsuba']:9.5f} "
          f"{100 * image['rel_diff']:+6.2f}%")
    print(f"time at {args.spp} spp on {args.threads} threads: pam {t_pam:.2f} s, "
          f"Mitsuba llvm_ad_rgb {t_mts:.2f} s")
    print(f"relMSE vs Mitsuba at {args.ref_spp} spp: pam {report['relmse_pam']:.5f}, "
          f"Mitsuba {report['relmse_mitsuba']:.5f} at {args.spp} spp; "
          f"pam at equal time ({spp_eq} spp) {report['relmse_pam_equal_time']:.5f}")


if __name__ == "__main__":
    main()
