#!/usr/bin/python3
"""E57 reading and writing speed, whole processes, in one run on one machine.

10^7 points (uniform in a 100 m cube, 16-bit colour) written as a binary PLY, translated to E57
(`lsproj translate`, the E57 writer), then the E57 file translated to LAS and to PLY (the reader;
translate reads its input twice: once for the count and bounds, once to write); each the minimum
and median of `repeats` runs, with the peak resident memory. The LAS and PLY from E57 are compared
with the PLY's own translation to LAS (the same coordinates and colours).

Usage: perf/e57_speed.py RECORD.json [--lsproj build/lsproj] [--points 10000000] [--repeats 3]
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import tempfile
import time

import numpy as np


def timed(cmd):
    """Seconds and peak resident kilobytes of one process (GNU time)."""
    t0 = time.perf_counter()
    r = subprocess.run(["/usr/bin/time", "-f", "%M", *cmd], check=True, capture_output=True, text=True)
    return time.perf_counter() - t0, int(r.stderr.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("record")
    ap.add_argument("--lsproj", default="build/lsproj")
    ap.add_argument("--points", type=int, default=10_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    n = a.points
    with tempfile.TemporaryDirectory() as d:
        rng = np.random.default_rng(1)
        rec = np.zeros(n, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("r", "<u2"), ("g", "<u2"), ("b", "<u2")])
        for k in "xyz":
            rec[k] = rng.random(n) * 100
        for k in "rgb":
            rec[k] = rng.integers(0, 65536, n)
        header = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty double x\nproperty double y\n"
                  "property double z\nproperty ushort red\nproperty ushort green\nproperty ushort blue\nend_header\n" % n)
        ply, e57 = os.path.join(d, "in.ply"), os.path.join(d, "in.e57")
        with open(ply, "wb") as f:
            f.write(header.encode())
            f.write(rec.tobytes())
        rows = []
        for name, src, dst in [("PLY -> E57 (writer)", ply, e57), ("E57 -> LAS (reader)", e57, os.path.join(d, "out.las")),
                               ("E57 -> PLY (reader)", e57, os.path.join(d, "out.ply")),
                               ("PLY -> LAS (for comparison)", ply, os.path.join(d, "ply.las"))]:
            runs = [timed([a.lsproj, "translate", src, "-o", dst, "--quiet"]) for _ in range(a.repeats)]
            secs = [s for s, _ in runs]
            rows.append({"job": name, "points": n, "seconds_min": min(secs), "seconds_median": statistics.median(secs),
                         "points_per_second": n / min(secs), "peak_kb": max(m for _, m in runs),
                         "bytes_in": os.path.getsize(src)})
        same = subprocess.run(["cmp", os.path.join(d, "out.las"), os.path.join(d, "ply.las")]).returncode == 0
    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "")
    doc = {"benchmark": "e57_speed", "command": "perf/e57_speed.py " + a.record, "commit": commit,
           "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": f"{cpu}, {os.cpu_count()} hardware threads, {platform.system()} {platform.machine()}",
           "rows": rows, "e57_las_equals_ply_las": same}
    with open(a.record, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    for r in rows:
        print(f"{r['job']:30s} {r['seconds_min']:7.2f} s  {r['points_per_second'] / 1e6:6.2f} Mpoints/s  {r['peak_kb'] / 1024:7.1f} MiB")
    print("E57 -> LAS equals PLY -> LAS:", same)


if __name__ == "__main__":
    main()
