#!/usr/bin/env python3
"""How far a model's surface moves under a half or quarter turn about each of its axes.

For every object of a BOP models folder (PLY, millimetres): 4,000 points drawn uniformly over
the surface (seeded), turned by 90 and 180 degrees about the x, y and z axes through the
points' mean, and scored as bop_toolkit scores a pose error, as a fraction of the model's
diameter (models_info.json): ADD, the mean distance of each point to where it was, and ADD-S,
the mean distance to the nearest of 1,000 of the original points. A turn about the axis a
scene keeps vertical with an ADD-S near 0 is one the depth can barely tell from the identity:
only texture and small parts tell the object's heading.

  python3 train/bench/flip_symmetry.py DATASET/models 6 7 8
"""
import json
import struct
import sys
from pathlib import Path

import numpy as np


def load_ply(path):
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().split("\n")
    count = lambda element: int(next(l for l in header if l.startswith(element)).split()[-1])
    vertices, faces = count("element vertex"), count("element face")
    floats = sum(1 for l in header if l.startswith("property float"))
    if floats < 3 or "format binary_little_endian" not in header[1]:
        sys.exit(f"{path}: expected a binary little-endian PLY with float x, y, z first")
    v = np.frombuffer(data, "<f4", vertices * floats, end).reshape(vertices, floats)
    at, tris = end + vertices * floats * 4, []
    for _ in range(faces):
        n = data[at]
        idx = struct.unpack_from(f"<{n}i", data, at + 1)
        tris += [(idx[0], idx[k], idx[k + 1]) for k in range(1, n - 1)]
        at += 1 + 4 * n
    return v[:, :3].astype(np.float64), np.array(tris)


def surface_points(p, f, n, seed=0):
    rng = np.random.default_rng(seed)
    a, b, c = p[f[:, 0]], p[f[:, 1]], p[f[:, 2]]
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    pick = rng.choice(len(f), n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n))[:, None], rng.random(n)[:, None]
    return (1 - r1) * a[pick] + r1 * (1 - r2) * b[pick] + r1 * r2 * c[pick]


def turn(axis, degrees):
    t = np.radians(degrees)
    i, j = [k for k in range(3) if k != axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = np.cos(t), -np.sin(t), np.sin(t), np.cos(t)
    return r


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    models = Path(sys.argv[1])
    info = json.loads((models / "models_info.json").read_text())
    for obj in map(int, sys.argv[2:]):
        p, f = load_ply(models / f"obj_{obj:06d}.ply")
        x = surface_points(p, f, 4000)
        centre, reference = x.mean(0), x[::4]
        diameter = info[str(obj)]["diameter"]
        print(f"obj {obj}: diameter {diameter:.1f} mm, extent {np.ptp(x, 0).round(1)} mm")
        for degrees in (90, 180):
            for axis in range(3):
                y = (x - centre) @ turn(axis, degrees).T + centre
                add = np.linalg.norm(y - x, axis=1).mean() / diameter
                near = np.sqrt(((y[:, None] - reference[None]) ** 2).sum(-1)).min(1)
                print(f"  {degrees:3d} deg about {'xyz'[axis]}: ADD {add:.3f} d, "
                      f"ADD-S {near.mean() / diameter:.3f} d")


if __name__ == "__main__":
    main()
