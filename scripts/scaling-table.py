#!/usr/bin/env python3
"""Prints the markdown table of a perf/scaling record (perf/results/scaling-*.json)."""
import json
import sys

record = json.load(open(sys.argv[1]))
print(f"`{record['command'].split()[0]}` on {record['threads']} threads, {record['date']}, commit {record.get('commit', '?')[:7]}:")
print()
print("| N | noise (spacings) | seconds | points/s | exact pass 1 | m heaviest | error before → after |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for j in record["jobs"]:
    print(f"| {j['n']:,} | {j['noise_spacings']:g} | {j['seconds']:.2f} | {j['points_per_second']:,.0f} | "
          f"{j['exact_pass_one']} | {j['min_support_heaviest']:,} | {j['error_before']:.3e} → {j['error_after']:.3e} |")
print()
print("Fitted exponent b of time ~ N^b: " + ", ".join(f"{float(k):g} spacings {b:.3f}" for k, b in record["exponents"].items()) + ".")
