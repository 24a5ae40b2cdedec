#!/usr/bin/env python3
"""Where a smoothed cloud's error is: its points binned by how far the true surface turns near them.

Reads the files `perf/thinning_quality ... dump=DIR` writes (n distances to the mesh over its
diagonal, then n x, y, z, as little-endian doubles) and the mesh they were scored on. Each point's
bin is the least cosine between the true normal at its nearest surface sample and the normals of
the samples within R mean spacings of it (1: flat there; 0 or less: the surface turns by 90 degrees
or more, a crease, a thin part). Each file is binned by its own points, so results in another
order (PCL's) compare too. Prints a Markdown table: each bin's share of the points and mean error.

Usage: error_by_curvature.py MESH.off R FILE.bin... [--every K] (every K-th point; default 5)
Needs python3-numpy and python3-scipy.
"""
import argparse

import numpy as np
from scipy.spatial import cKDTree

BINS = [(0.99, 1.01), (0.95, 0.99), (0.85, 0.95), (0.5, 0.85), (0.0, 0.5), (-1.01, 0.0)]
SAMPLES = 400_000


def read_off(path):
    tokens = open(path).read().split()
    if tokens[0] != "OFF":
        raise SystemExit(f"{path}: not an OFF file")
    nv, nf = int(tokens[1]), int(tokens[2])
    at = 4
    vertices = np.array(tokens[at:at + 3 * nv], float).reshape(nv, 3)
    at += 3 * nv
    faces = np.array(tokens[at:at + 4 * nf], int).reshape(nf, 4)
    if (faces[:, 0] != 3).any():
        raise SystemExit(f"{path}: only triangles are read")
    return vertices, faces[:, 1:]


def surface_samples(vertices, faces, count, seed=0):
    """Points uniform by area on the mesh, with their triangles' unit normals, and the area."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    areas = np.linalg.norm(normals, axis=1) / 2
    normals /= np.maximum(np.linalg.norm(normals, axis=1), 1e-300)[:, None]
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(faces), count, p=areas / areas.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    points = a[pick] + u[:, None] * (b[pick] - a[pick]) + v[:, None] * (c[pick] - a[pick])
    return points, normals[pick], areas.sum()


def read_dump(path):
    values = np.fromfile(path, dtype="<f8")
    n = values.size // 4
    if values.size != 4 * n:
        raise SystemExit(f"{path}: not n distances and n points")
    return values[:n], values[n:].reshape(n, 3)


def least_cosine(points, samples, sample_normals, radius):
    tree = cKDTree(samples)
    _, nearest = tree.query(points)
    own = sample_normals[nearest]
    near = tree.query_ball_point(points, radius)
    return np.array([(sample_normals[ids] @ own[i]).min() if ids else 1.0 for i, ids in enumerate(near)])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh")
    ap.add_argument("radius", type=float, help="in mean spacings of the dumped cloud")
    ap.add_argument("files", nargs="+")
    ap.add_argument("--every", type=int, default=5)
    args = ap.parse_args()
    vertices, faces = read_off(args.mesh)
    samples, sample_normals, area = surface_samples(vertices, faces, SAMPLES)
    columns = []
    for path in args.files:
        distances, points = read_dump(path)
        spacing = np.sqrt(area / len(points))
        keep = np.arange(0, len(points), args.every)
        cosines = least_cosine(points[keep], samples, sample_normals, args.radius * spacing)
        columns.append((distances[keep], cosines))
    print("| least cosine within %g spacings | " % args.radius + " | ".join(args.files) + " |")
    print("| --- |" + " --- |" * len(args.files))
    for lo, hi in BINS:
        cells = []
        for distances, cosines in columns:
            inside = (cosines > lo) & (cosines <= hi)
            mean = distances[inside].mean() if inside.any() else float("nan")
            cells.append(f"{inside.mean():.3f}: {mean:.3e}")
        print(f"| ({lo:g}, {hi:g}] | " + " | ".join(cells) + " |")
    print("| all | " + " | ".join(f"1: {d.mean():.3e}" for d, _ in columns) + " |")


if __name__ == "__main__":
    main()
