#!/usr/bin/python3
"""Tables and pictures of the thinning-quality benchmark, from its JSON records.

Reads perf/results/thinning-quality-*.json (perf/thinning_quality's output) and writes
  - a markdown table per record: for every shape and noise level, lsproj's default against the
    most accurate peer setting (error ratio, throughput ratio) -> stdout, or --markdown FILE;
  - one PNG per shape (--pictures DIR): error against throughput, one panel per noise level, every
    peer setting a point, lsproj's settings a curve, its default marked.
Usage: scripts/quality-report.py RECORD.json... [--curves SWEEP.json...] [--markdown FILE] [--pictures DIR]
(--curves: records whose fixed-support lsproj rows, m=..., draw lsproj's curve; their other rows are
not used, since they may come from other code.)
"""
import argparse
import collections
import json
import os


def load(paths):
    """The rows of the records; where two records hold the same shape and noise level, the later
    record's rows (by its date) replace the earlier one's (a re-run after the code changed)."""
    docs = []
    for p in paths:
        with open(p) as f:
            doc = json.load(f)
        doc["path"] = p
        docs.append(doc)
    docs.sort(key=lambda d: d.get("date", ""))
    cells = {}
    for doc in docs:
        mine = collections.defaultdict(list)
        for r in doc["rows"]:
            r["record"] = os.path.basename(doc["path"])
            r["commit"] = doc.get("commit", "")
            mine[(r["shape"], r["noise_spacings"])].append(r)
        cells.update(mine)
    return [r for key in sorted(cells) for r in cells[key]]


def table(rows):
    by = collections.defaultdict(list)
    for r in rows:
        by[(r["shape"], r["noise_spacings"])].append(r)
    out = ["| shape | noise (spacings) | input error | lsproj default | points/s | best peer | its error | its points/s | error ratio | speed ratio |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    worst = None
    for (shape, noise), rs in sorted(by.items()):
        inp = next((r for r in rs if r["method"] == "input"), None)
        default = next((r for r in rs if r["method"] == "lsproj" and r["setting"] == "default"), None)
        peers = [r for r in rs if r["method"] not in ("input", "lsproj")]
        if not default or not peers:
            continue
        best = min(peers, key=lambda r: r["error"])
        ratio = default["error"] / best["error"]
        speed = default["points_per_second"] / best["points_per_second"]
        worst = ratio if worst is None else max(worst, ratio)
        out.append(f"| {shape} | {noise:g} | {inp['error']:.3e} | {default['error']:.3e} | {default['points_per_second']:,.0f} | "
                   f"{best['method'].split()[0]} {best['setting']} | {best['error']:.3e} | {best['points_per_second']:,.0f} | "
                   f"{ratio:.3f} | {speed:.2f} |")
    if worst is not None:
        out.append("")
        out.append(f"Largest error ratio (lsproj default / most accurate peer setting): {worst:.3f}.")
    return "\n".join(out)


def pictures(rows, folder, points=1000000):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    os.makedirs(folder, exist_ok=True)
    shapes = sorted({r["shape"] for r in rows})
    for shape in shapes:
        rs = [r for r in rows if r["shape"] == shape]
        levels = sorted({r["noise_spacings"] for r in rs})
        fig, axes = plt.subplots(1, len(levels), figsize=(3.6 * len(levels), 3.6), squeeze=False)
        for ax, level in zip(axes[0], levels):
            here = [r for r in rs if r["noise_spacings"] == level and r["method"] != "input"]
            inp = next((r for r in rs if r["noise_spacings"] == level and r["method"] == "input"), None)
            for method, marker in (("CGAL jet_smooth_point_set", "s"), ("PCL MovingLeastSquares order 2", "^")):
                pts = [r for r in here if r["method"] == method]
                if pts:
                    ax.scatter([r["points_per_second"] for r in pts], [r["error"] for r in pts], marker=marker,
                               label=method.split()[0] + " " + method.split()[1], zorder=3)
                    for r in pts:
                        ax.annotate(r["setting"], (r["points_per_second"], r["error"]), fontsize=6,
                                    textcoords="offset points", xytext=(3, 3))
            ours = sorted([r for r in here if r["method"] == "lsproj" and r["setting"].startswith("m=")],
                          key=lambda r: int(r["setting"][2:].split(",")[0]))
            if ours:
                ax.plot([r["points_per_second"] for r in ours], [r["error"] for r in ours], "-o", ms=3,
                        label="lsproj, fixed min-support m (sweep run)", color="C2")
                for r in ours:
                    ax.annotate(r["setting"], (r["points_per_second"], r["error"]), fontsize=6,
                                textcoords="offset points", xytext=(3, -8))
            default = [r for r in here if r["method"] == "lsproj" and r["setting"] == "default"]
            if default:
                ax.scatter([default[0]["points_per_second"]], [default[0]["error"]], marker="*", s=120, color="C3",
                           label="lsproj default", zorder=4)
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:,.0f}"))
            ax.set_xlabel("throughput (points/s, 2 threads)")
            ax.set_ylabel("mean distance to the mesh / bbox diagonal")
            title = f"noise {level:g} spacings"
            if inp:
                title += f" (input {inp['error']:.2e})"
            ax.set_title(title, fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
        axes[0][0].legend(fontsize=7)
        n = points
        fig.suptitle(f"{shape}: thinning error against throughput ({n:,} points, lower left is better)")
        fig.tight_layout()
        path = os.path.join(folder, f"quality-{shape}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print("written:", path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("records", nargs="+")
    ap.add_argument("--curves", nargs="*", default=[])
    ap.add_argument("--markdown")
    ap.add_argument("--pictures")
    a = ap.parse_args()
    rows = load(a.records)
    text = table(rows)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    if a.pictures:
        curves = [r for r in load(a.curves) if r["method"] == "lsproj" and r["setting"].startswith("m=")]
        pictures(rows + curves, a.pictures)


if __name__ == "__main__":
    main()
