#!/usr/bin/python3
"""The Python module's cost against the CLI's, in one run on one machine.

For N = 10^4 and 10^6 points of a noisy wave (1 spacing of noise): the CLI thinning a PLY
(`lsproj thin`, whole process, and its report's compute stages: index, spacing, project), a Python
process doing the same (import, read, lsproj.thin, write), and the call lsproj.thin(xyz) alone;
each the minimum of `repeats` runs. Then the peak resident memory of lsproj.thin on 2*10^6 points
(a fresh interpreter, /proc's VmHWM) against the arrays (input and result) plus the CLI's own peak
for that file plus the interpreter's peak with numpy and lsproj imported.

Usage: PYTHONPATH=build/python perf/python_overhead.py RECORD.json [--lsproj build/lsproj] [--repeats 3]
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import lsproj


def wave(n, seed=1):
    rng = np.random.default_rng(seed)
    u, v = rng.random(n), rng.random(n)
    spacing = 1.0 / np.sqrt(n)
    z = 0.1 * np.sin(2 * np.pi * u) * np.sin(2 * np.pi * v) + spacing * rng.standard_normal(n)
    return np.column_stack([u, v, z])


def wall(cmd, env=None):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


SCRIPT = """
import sys, lsproj
xyz, attrs = lsproj.read(sys.argv[1])
lsproj.write(sys.argv[2], lsproj.thin(xyz), attrs)
"""

PEAK = """
import sys, numpy as np, lsproj
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
base = hwm()
if sys.argv[1] != "none":
    xyz, _ = lsproj.read(sys.argv[1])
    base = hwm()
    out = lsproj.thin(xyz)
print(base, hwm())
"""


def machine():
    model = "unknown CPU"
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model}, {os.cpu_count()} hardware threads, {platform.system()} {platform.machine()}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("record")
    ap.add_argument("--lsproj", default="build/lsproj")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    env = dict(os.environ)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n in (10_000, 1_000_000):
            xyz = wave(n)
            scan, out, report = f"{d}/scan.ply", f"{d}/out.ply", f"{d}/r.json"
            lsproj.write(scan, xyz)
            cli = min(wall([a.lsproj, "thin", scan, "-o", out, "--quiet", "--report", report]) for _ in range(a.repeats))
            with open(report) as f:
                stages = json.load(f)["seconds"]
            cli_compute = stages.get("index", 0) + stages.get("spacing", 0) + stages["project"]
            script = min(wall([sys.executable, "-c", SCRIPT, scan, f"{d}/py.ply"], env) for _ in range(a.repeats))
            same = open(out, "rb").read() == open(f"{d}/py.ply", "rb").read()
            calls = []
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                lsproj.thin(xyz)
                calls.append(time.perf_counter() - t0)
            call = min(calls)
            rows.append({"points": n, "cli_seconds": cli, "cli_compute_seconds": cli_compute,
                         "python_script_seconds": script, "python_call_seconds": call,
                         "script_over_cli": script / cli, "call_over_cli_compute": call / cli_compute,
                         "same_bytes": same})
            print(f"{n:>9,} points: CLI {cli:.3f} s (compute {cli_compute:.3f} s), Python script {script:.3f} s "
                  f"({script / cli:.2f}x), lsproj.thin {call:.3f} s ({call / cli_compute:.2f}x the CLI's compute), "
                  f"same bytes {same}", flush=True)
        n = 2_000_000
        scan = f"{d}/big.ply"
        lsproj.write(scan, wave(n))
        subprocess.run([a.lsproj, "thin", scan, "-o", f"{d}/out.ply", "--quiet", "--report", f"{d}/r.json"], check=True)
        with open(f"{d}/r.json") as f:
            cli_peak = json.load(f)["memory"]["peak_resident_bytes"]
        idle = subprocess.run([sys.executable, "-c", PEAK, "none"], check=True, capture_output=True, text=True, env=env)
        interpreter = int(idle.stdout.split()[1])
        run = subprocess.run([sys.executable, "-c", PEAK, scan], check=True, capture_output=True, text=True, env=env)
        after_read, peak = map(int, run.stdout.split())
        arrays = 2 * n * 3 * 8
        bound = arrays + cli_peak + interpreter
        memory = {"points": n, "python_peak_bytes": peak, "after_read_bytes": after_read,
                  "interpreter_bytes": interpreter, "arrays_bytes": arrays, "cli_peak_bytes": cli_peak,
                  "bound_bytes": bound, "within_bound": peak <= bound}
        print(f"{n:,} points: Python peak {peak / 2**20:.0f} MiB against the arrays {arrays / 2**20:.0f} MiB + the "
              f"CLI's peak {cli_peak / 2**20:.0f} MiB + the interpreter {interpreter / 2**20:.0f} MiB = "
              f"{bound / 2**20:.0f} MiB", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    record = {"benchmark": "python_overhead", "command": "perf/python_overhead.py " + " ".join(sys.argv[1:]),
              "commit": commit, "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "machine": machine(),
              "threads": os.cpu_count(), "rows": rows, "memory": memory}
    with open(a.record, "w") as f:
        json.dump(record, f, indent=2)
        f.write("\n")


if __name__ == "__main__":
    main()
