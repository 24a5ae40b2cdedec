#!/usr/bin/python3
"""Regenerates the generated parts of docs/ so that re-running a benchmark never means editing prose.

  <!-- help:CMD --> ... <!-- end -->    the output of `lsproj CMD --help` (docs/commands/*.md)
  <!-- table:NAME --> ... <!-- end -->  a table from the latest record of benchmark NAME in perf/results/
  <!-- plot:NAME --> ... <!-- end -->   a matplotlib plot (PNG under docs/plots/) from that record

Usage: scripts/docs.py [--lsproj build/lsproj] [--check]   (--check: exit 1 where a page would change)
Run it with Debian's /usr/bin/python3 (python3-matplotlib) for the plots.
"""
import argparse
import glob
import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHECK_ONLY = False
BLOCK = re.compile(r"(<!-- (help|table|plot):([\w-]+) -->\n)(.*?)(<!-- end -->)", re.S)


def latest(name):
    """The newest record (by its date, then its file name) of a benchmark: perf/results/NAME-*.json."""
    best = None
    for path in glob.glob(os.path.join(ROOT, "perf", "results", name + "-*.json")):
        with open(path) as f:
            doc = json.load(f)
        if isinstance(doc, list):  # records written before the record head existed
            doc = {"rows": doc, "date": "", "command": "", "commit": ""}
        key = (doc.get("date", ""), path)
        if best is None or key > best[0]:
            best = (key, path, doc)
    if best is None:
        sys.exit(f"docs.py: no record perf/results/{name}-*.json")
    return best[1], best[2]


def source_line(path, doc):
    parts = [f"`{doc['command']}`" if doc.get("command") else None, doc.get("machine"), doc.get("date"),
             f"commit {doc['commit'][:7]}" if doc.get("commit") else None]
    return "From `" + os.path.relpath(path, ROOT) + "`: " + ", ".join(p for p in parts if p) + ".\n\n"


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def table_scaling(doc):
    rows = [[f"{j['n']:,}", f"{j['noise_spacings']:g}", f"{j['seconds']:.2f}", f"{j['points_per_second']:,.0f}",
             j["exact_pass_one"], f"{j['min_support_heaviest']:,}", f"{j['error_before']:.3e} → {j['error_after']:.3e}"]
            for j in doc["jobs"]]
    exps = ", ".join(f"{float(k):g} spacings {b:.3f}" for k, b in doc["exponents"].items())
    return md_table(["N", "noise (spacings)", "seconds", "points/s", "exact pass 1", "m heaviest",
                     "error before → after"], rows) + f"\nFitted exponent b of time ~ N^b: {exps}.\n"


def table_fast_path(doc):
    rows = [[f"{r['n']:,}", r["preset"], r["queries"], f"{r['fast_qps_1_thread']:,.0f}",
             f"{r['fast_qps_all_threads']:,.0f}", f"{r['direct_qps_all_threads']:,.0f}", f"{r['fast_over_direct']:.0f}",
             f"{r['threads_scaling']:.2f}", f"{r['gather_floor_qps']:,.0f}", f"{r['fraction_of_floor']:.3f}",
             f"{100 * r['exact_pass_one_rate']:.2f} %", f"{100 * r['fallback_rate']:.2f} %"] for r in doc["rows"]]
    return md_table(["N", "preset", "queries", "fast, 1 thread q/s", "fast, all threads q/s", "direct q/s",
                     "fast / direct", "threads / 1", "gather floor q/s", "fast / floor", "exact pass 1",
                     "fallbacks"], rows)


def table_table1(doc):
    rows = [[f"{r['n']:,}", r["preset"], r.get("fit", ""), f"{r['h']:.3g}", f"{r['mean_passes']:.2f}",
             f"{r['mean_sub_cloud']:.1f}", f"{r['direct_seconds']:.4f}", f"{r['fast_seconds']:.4f}",
             f"{r['relative_error']:.3e}", "yes" if r.get("fast_equals_direct") else "no"] for r in doc["rows"]]
    return md_table(["N", "preset", "fit", "h", "mean passes", "mean final sub-cloud", "direct s", "fast s (incl. index)",
                     "relative error", "fast = direct"], rows)


def table_normals(doc):
    methods = sorted({r["method"] for r in doc["rows"]}, key=lambda m: (not m.startswith("lsp"), m))
    cells = {}
    for r in doc["rows"]:
        cells[(r["shape"], r["noise_over_spacing"], r["method"])] = r
    keys = sorted({(r["shape"], r["noise_over_spacing"]) for r in doc["rows"]})
    rows = []
    for shape, noise in keys:
        row = [shape, f"{noise:g}"]
        for m in methods:
            c = cells.get((shape, noise, m))
            row.append(f"{c['mean_angle_error_deg']:.3g}° / {c['oriented_fraction']:.4f}" if c else "")
        rows.append(row)
    return md_table(["shape", "noise / spacing"] + methods, rows) + "\nCells: mean angle error / fraction oriented.\n"


def table_min_support_rule(doc):
    rows = [[name, f"{r['wall_seconds']:.1f}", f"{r['queries_per_second']:,.0f}", r["exact_pass_one"],
             f"{r['min_support_heaviest']:,}", f"{r['peak_kb'] / 1e6:.2f}"] for name, r in doc["runs"].items()]
    return f"{doc['scan']}.\n\n" + md_table(["code", "wall s", "queries/s", "exact pass 1", "m heaviest", "peak GB"], rows)


def table_out_of_core(doc):
    """Whole thinning jobs: one row a run; the fitted exponent of time in N and the 10^9 projection
    from the out-of-core runs (or every run where there are fewer than two)."""
    import math
    rows, fit = [], []
    for r in doc["rows"]:
        ooc = r.get("out_of_core")
        same = r.get("same_bytes_as_in_memory")
        rows.append([r.get("job", "thin"), f"{r['points']:,}", "out of core" if ooc else "in memory",
                     f"{r['memory']['budget_bytes'] / 2**30:.1f}",
                     f"{r['wall_s']:.0f}", f"{r['points_per_s']:,.0f}", f"{r['peak_rss_bytes'] / 1e9:.2f}",
                     f"{ooc['temp_bytes_written'] / 1e9:.1f}" if ooc else "—",
                     ooc["subtrees"] if ooc else "—", "yes" if same else ("no" if same is False else "—")])
        if ooc and r.get("job", "thin") == "thin":
            fit.append((r["points"], r["wall_s"], ooc["temp_bytes_written"]))
    text = md_table(["job", "points", "mode", "budget GiB", "wall s", "points/s", "peak RSS GB", "temp written GB",
                     "subtrees", "same bytes as in memory"], rows)
    if len(fit) >= 2:
        xs = [math.log(n) for n, _, _ in fit]
        ys = [math.log(t) for _, t, _ in fit]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        a = my - b * mx
        n_big, (n_last, _, w_last) = 1e9, max(fit)
        text += (f"\nOut-of-core thinning's wall time fitted as a power of N: exponent {b:.3f} over {len(fit)} runs. "
                 f"Projected for 10^9 points: {math.exp(a + b * math.log(n_big)) / 3600:.1f} h, "
                 f"{w_last / n_last * n_big / 1e9:.0f} GB of temporary writes (at the largest run's "
                 f"{w_last / n_last:.0f} bytes a point).\n")
    return text


def table_cluster(doc):
    """A job split into 1, 2, 4 ... parts on the local Slurm: one row a split; then the projected wall
    time of a 10^9-point job on 64 such nodes from the most-split run (plan and merge on one node,
    the parts' work spread over the nodes with the measured imbalance, everything linear in N)."""
    body = doc["rows"]
    one, n = body["one_process"], body["points"]
    rows = []
    for r in body["splits"]:
        rows.append([r["parts"], f"{r['plan_s']:.1f}", f"{r['part_s_sum']:.1f}",
                     f"{r['part_s_min']:.1f} / {r['part_s_mean']:.1f} / {r['part_s_max']:.1f}",
                     f"{r['part_s_max'] / r['part_s_mean']:.2f}", f"{r['parts_over_one_process']:.2f}",
                     f"{r['merge_s']:.1f}",
                     "yes" if r["same_bytes_as_one_process"] else "no"])
    text = (f"{n:,} points (the wave at a quarter spacing of noise, binary PLY); one process: "
            f"`lsproj thin` {one['wall_s']:.1f} s ({one['points_per_s']:,.0f} points/s, peak "
            f"{one['peak_rss_bytes'] / 1e9:.2f} GB); every process on {body['cpus_per_task']} threads "
            f"(SLURM_CPUS_PER_TASK), the tasks one at a time.\n\n")
    text += md_table(["parts", "plan s", "parts' sum s", "part s fastest / mean / slowest", "slowest / mean",
                      "parts' sum / one process", "merge s", "same bytes"], rows)
    r = max(body["splits"], key=lambda x: x["parts"])
    scale, nodes = 1e9 / n, 64
    plan, merge = r["plan_s"] * scale, r["merge_s"] * scale
    parts = r["part_s_sum"] * scale / nodes * (r["part_s_max"] / r["part_s_mean"])
    single = one["wall_s"] * scale
    text += (f"\nProjected for 10^9 points on {nodes} nodes like this one (from the {r['parts']}-part run, linear "
             f"in N): plan {plan / 60:.0f} min and merge {merge / 60:.0f} min on one node, the parts "
             f"{parts / 60:.0f} min (their work over {nodes} nodes, times the measured slowest/mean "
             f"{r['part_s_max'] / r['part_s_mean']:.2f}): {(plan + parts + merge) / 60:.0f} min in all, against "
             f"{single / 3600:.1f} h in one process. The plan and the merge, which stream the whole scan on "
             f"one node, are then {(plan + merge) / (plan + parts + merge) * 100:.0f} % of the wall time.\n")
    return text


def table_register(doc):
    keys = list(doc["rows"][0].keys())
    return md_table(keys, [[f"{r[k]:.4g}" if isinstance(r[k], float) else r[k] for k in keys] for r in doc["rows"]])


def table_figures(_doc):
    def fig(name):
        with open(os.path.join(ROOT, "perf", "pictures", name + ".json")) as f:
            return json.load(f)
    f3, f4, f5, f7, f8, f10, f11, reg = (fig(n) for n in
                                         ["fig3", "fig4", "fig5", "fig7", "fig8", "fig10", "fig11", "register"])
    e3 = {f"{r['rho']:g}": r["relative_error"] for r in f3["rows"]}

    def bar(d, unit="units"):
        return f" The black bar is {d['scale_bar']:g} {unit}."

    def thinned(d):
        b, a = d["mean_distance_before"], d["mean_distance_after"]
        return f"mean distance to the curve {b:.3g} → {a:.3g} ({b / a:.2f} × closer)."
    rows = [
        ["![fig3](plots/fig3.png)", f"**Fig. 3** — relative error of the Table 1 projection (20 test points, paper "
         f"preset) against noise thickness ρ at N = 60,000: {e3['0']:.3g} at ρ = 0, {e3['0.005']:.3g} at 0.005, "
         f"{e3['0.01']:.3g} at 0.01; it grows with ρ, as in the paper."],
        ["![fig4](../perf/pictures/fig4.png)", f"**Fig. 4** — thinning {f4['points']} noisy points (σ = 0.03) of a "
         f"closed planar B-spline curve (blue) with the defaults, input left, thinned right: {thinned(f4)}" + bar(f4)],
        ["![fig5](../perf/pictures/fig5.png)", f"**Fig. 5** — the same for {f5['points']} points of a 3-D helix "
         f"(σ = 0.03 per axis): {thinned(f5)}" + bar(f5)],
        ["![fig7](../perf/pictures/fig7.png)", f"**Fig. 7** — `lsproj normals` on a {f7['points']}-point torus "
         f"(noise 0.005): mean angle error {f7['mean_angle_error_deg']:.2f}°, {f7['oriented_outwards']} of "
         f"{f7['points']} oriented outwards (red: outwards)." + bar(f7)],
        ["![fig8](../perf/pictures/fig8.png)", f"**Fig. 8** — `lsproj curve`: two curves (blue; one outside the "
         f"cylinder, one inside) onto a {f8['points']:,}-point cylinder of radius 1 with noise 0.01; the fitted "
         f"B-splines (red) lie {f8['curves'][0]['mean_distance']:.2g} and {f8['curves'][1]['mean_distance']:.2g} "
         f"from the true cylinder on average." + bar(f8)],
        ["![fig10](../perf/pictures/fig10.png)", f"**Fig. 10** — `lsproj contour` on a 256 × 256 CT-like slice (a "
         f"bright wall 12 px thick, noise σ = 25 grey levels), threshold 160, {f10['pixels']:,} pixels: the circle "
         f"(blue) converged in {f10['rounds']} rounds to the red closed B-spline, within "
         f"{f10['max_offset_px']:.2f} px of the wall's centre line." + bar(f10, "pixels")],
        ["![fig11](../perf/pictures/fig11.png)", f"**Fig. 11** — thinning a dense 2-D band of {f11['points']} points "
         f"(σ = 0.06) with neighbourhoods of about 100 points: quadratic MLS (k = 100, green, left) against LSP "
         f"with min-support 100 (red, right): mean distance to the true curve {f11['mean_distance_input']:.3g} "
         f"(input) → {f11['mean_distance_mls']:.3g} (MLS), {f11['mean_distance_lsp']:.3g} (LSP)." + bar(f11)],
        ["![register](../perf/pictures/register.png)", f"**Registration** — `lsproj register` of a patch (blue) "
         f"turned 15° and shifted, onto the surface (grey); red: the patch moved by the result. "
         f"{reg['iterations']} iterations, RMS {reg['rms']:.3g}, rotation left {reg['rotation_error_deg']:.2f}° "
         f"from the truth." + bar(reg)],
    ]
    return md_table(["picture", "what it shows"], rows)


def table_laz(doc):
    """LAZ against LAS on one scan, a row a point format: sizes, then each pass's seconds and points/s;
    laz-perf (WASM, one thread) decoding the same LAZ in the same run."""
    rows = []
    for r in doc["rows"]:
        def rate(k):
            x = r[k]
            return f"{x['seconds']:.2f} s, {x['points_per_s'] / 1e6:.2f} M/s"
        lp = r["laz_perf_decode"]
        rows.append([r["point_format"], f"{r['las_bytes'] / 1e6:.1f}", f"{r['laz_bytes'] / 1e6:.1f}", f"{r['ratio']:.2f}",
                     rate("write_las"), rate("write_laz"), rate("read_las_2_threads"), rate("read_laz_1_thread"),
                     rate("read_laz_2_threads"),
                     "not installed" if lp is None else
                     f"{lp['seconds']:.2f} s, {lp['points_per_s'] / 1e6:.2f} M/s" + ("" if lp["same_records"] else " (records differ)")])
    n = doc["rows"][0]["points"]
    text = (f"{n:,} points (an airborne-like scan in scan order); M/s: million points a second; reading streams the "
            f"file chunk by chunk into columns, writing is one thread; laz-perf (node, WASM) decodes the same LAZ, "
            f"its records checked equal to lsproj's.\n\n")
    return text + md_table(["format", "LAS MB", "LAZ MB", "LAS / LAZ", "write LAS", "write LAZ", "read LAS (2 threads)",
                            "read LAZ (1 thread)", "read LAZ (2 threads)", "laz-perf decode"], rows)


def table_python_overhead(doc):
    rows = [[f"{r['points']:,}", f"{r['cli_seconds']:.3f}", f"{r['python_script_seconds']:.3f}",
             f"{r['script_over_cli']:.2f}", f"{r['cli_compute_seconds']:.3f}", f"{r['python_call_seconds']:.3f}",
             f"{r['call_over_cli_compute']:.2f}", "yes" if r["same_bytes"] else "no"] for r in doc["rows"]]
    m = doc["memory"]
    mib = lambda b: f"{b / 2**20:,.0f} MiB"
    return (md_table(["points", "CLI process (s)", "Python process (s)", "÷ CLI", "CLI compute (s)",
                      "lsproj.thin call (s)", "÷ CLI compute", "same bytes"], rows) +
            f"\nPeak resident memory of `lsproj.thin` on {m['points']:,} points: {mib(m['python_peak_bytes'])}, "
            f"against the arrays ({mib(m['arrays_bytes'])}, input and result) + the CLI's own peak on that file "
            f"({mib(m['cli_peak_bytes'])}) + the interpreter with numpy and lsproj ({mib(m['interpreter_bytes'])}) = "
            f"{mib(m['bound_bytes'])}: {'within' if m['within_bound'] else 'above'} it.\n")


def table_surface_fit(doc):
    rows = [[r["shape"], f"{100 * r['noise_over_diagonal']:g} %", f"{r['points_inside_target']:,}", f"{r['points_used']:,}",
             f"{r['control_u']} × {r['control_v']}", f"{r['cloud_to_surface_rms_over_sigma']:.3f}",
             f"{r['surface_to_true_rms_over_sigma']:.3f}", r["fold_overs"], r["base_rounds"], f"{r['seconds']:.2f}"]
            for r in doc["rows"]]
    return md_table(["patch", "σ / diagonal", "points inside", "used", "control net", "cloud → surface RMS / σ",
                     "surface → true RMS / σ", "fold-overs", "DBS rounds", "seconds (whole job)"], rows)


TABLES = {"surface_fit": table_surface_fit, "python_overhead": table_python_overhead, "laz": table_laz, "figures": table_figures, "scaling": table_scaling, "fast_path": table_fast_path, "table1": table_table1, "normals": table_normals,
          "min-support-rule": table_min_support_rule, "out-of-core": table_out_of_core, "cluster": table_cluster, "register": table_register, "throughput": table_register,
          "peers": table_register}


def plot(out, draw):
    """One labelled plot: draw(ax) adds the data, axes' labels and title; the grid, legend and PNG here."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    draw(ax)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_scaling(doc, out):
    def draw(ax):
        for k, b in doc["exponents"].items():
            jobs = [j for j in doc["jobs"] if f"{j['noise_spacings']:g}" == f"{float(k):g}"]
            ax.loglog([j["n"] for j in jobs], [j["seconds"] for j in jobs], "o-",
                      label=f"noise {float(k):g} spacings (time ~ N^{b:.2f})")
        ax.set_xlabel("points N")
        ax.set_ylabel("wall time of the thinning job (s)")
        ax.set_title(f"Whole thinning jobs on a noisy unit sphere, {doc['threads']} threads")
    plot(out, draw)


def plot_fig3(doc, out):
    def draw(ax):
        ax.plot([r["rho"] for r in doc["rows"]], [r["relative_error"] for r in doc["rows"]], "o-",
                label="paper preset, 20 test points")
        ax.set_xlabel("noise thickness ρ (σ / bounding-box diagonal)")
        ax.set_ylabel("relative error of the projection")
        ax.set_title("Fig. 3: Table 1's projection error against noise, N = 60,000")
    plot(out, draw)


PLOTS = {"scaling": plot_scaling, "fig3": plot_fig3}
# Records that live beside their pictures rather than in perf/results.
PICTURE_RECORDS = {"fig3": "perf/pictures/fig3.json", "figures": "perf/pictures/register.json"}


def fill(text, lsproj, page_dir):
    def replace(m):
        kind, name = m.group(2), m.group(3)
        if kind == "help":
            body = subprocess.run([lsproj, name, "--help"], check=True, capture_output=True, text=True).stdout
            return m.group(1) + "```\n" + body.rstrip() + "\n```\n" + m.group(5)
        if name in PICTURE_RECORDS:
            path = os.path.join(ROOT, PICTURE_RECORDS[name])
            with open(path) as f:
                doc = json.load(f)
        else:
            path, doc = latest(name)
        if kind == "table":
            return m.group(1) + source_line(path, doc) + TABLES[name](doc) + m.group(5)
        png = os.path.join(ROOT, "docs", "plots", name + ".png")
        if not CHECK_ONLY:
            os.makedirs(os.path.dirname(png), exist_ok=True)
            PLOTS[name](doc, png)
        return m.group(1) + f"![{name}]({os.path.relpath(png, page_dir)})\n\n" + source_line(path, doc) + m.group(5)
    return BLOCK.sub(replace, text)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lsproj", default=os.path.join(ROOT, "build", "lsproj"))
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    global CHECK_ONLY
    CHECK_ONLY = args.check
    changed = []
    for page in sorted(glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True)):
        with open(page) as f:
            text = f.read()
        new = fill(text, args.lsproj, os.path.dirname(page))
        if new != text:
            changed.append(os.path.relpath(page, ROOT))
            if not args.check:
                with open(page, "w") as f:
                    f.write(new)
    for c in changed:
        print(("stale: " if args.check else "updated: ") + c)
    return 1 if args.check and changed else 0


if __name__ == "__main__":
    sys.exit(main())
