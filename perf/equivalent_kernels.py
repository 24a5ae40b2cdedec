#!/usr/bin/env python3
"""How far any local polynomial fit can follow a crease: the equivalent kernels of a height fit.

A weighted least-squares height polynomial over a disc of unit radius, evaluated at its centre, is a
linear smoother: its height is sum_i k_i z_i with equivalent weights k_i. Two numbers of those
weights set what such a fit can do at a crease z = |x| (two planes meeting along a line through the
centre):
  - the noise it leaves: std = sqrt(n sum k_i^2) times sigma / sqrt(n);
  - the bias at the crease: sum k_i |x_i| times the crease's slope times the radius.
Bias grows with the radius R and the noise falls as 1 / R (n grows as R^2), so the best radius
leaves an error proportional to sqrt(std x bias): the last column compares fits and weights.
Prints a Markdown table. Needs python3-numpy.

Usage: equivalent_kernels.py [--points N]
"""
import argparse

import numpy as np


def basis(x, y, degree):
    return np.stack([x ** i * y ** (d - i) for d in range(degree + 1) for i in range(d + 1)], 1)


def equivalent(x, y, w, degree):
    b = basis(x, y, degree)
    normal = (b * w[:, None]).T @ b
    return w * (b @ np.linalg.solve(normal, np.eye(len(normal))[0]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=200_000)
    n = ap.parse_args().points
    rng = np.random.default_rng(1)
    r, t = np.sqrt(rng.random(n)), rng.random(n) * 2 * np.pi
    x, y = r * np.cos(t), r * np.sin(t)
    weights = [
        ("uniform", np.ones(n)),
        ("1 / (1 + (r / 0.6)^4)", 1 / (1 + (r / 0.6) ** 4)),
        ("1 / (1 + r^4)", 1 / (1 + r ** 4)),
        ("1 - r^2", 1 - r ** 2),
        ("(1 - r^2)^2", (1 - r ** 2) ** 2),
        ("(1 - r^2)^3", (1 - r ** 2) ** 3),
        ("exp(-r^2 / 0.32)", np.exp(-r ** 2 / 0.32)),
        ("exp(-r^2 / 0.5)", np.exp(-r ** 2 / 0.5)),
    ]
    print("| weights | degree | noise (std) | bias at the crease | sqrt(std x bias) |")
    print("| --- | --- | --- | --- | --- |")
    for name, w in weights:
        for degree in (1, 2, 4):
            k = equivalent(x, y, w, degree)
            std, bias = np.sqrt(n * (k ** 2).sum()), (k * np.abs(x)).sum()
            print(f"| {name} | {degree} | {std:.3f} | {bias:.4f} | {np.sqrt(std * bias):.4f} |")


if __name__ == "__main__":
    main()
