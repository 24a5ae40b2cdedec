#!/usr/bin/python3
"""Tables and pictures of the thinning-quality benchmark, from its JSON records.

Reads perf/results/thin-quality-*.json (perf/thinning_quality's output) and writes
  - a markdown table per record: for every shape and noise level, lsproj's default against the
    most accurate peer setting (error ratio, throughput ratio) -> stdout, or --markdown FILE;
  - one PNG per shape (--pictures DIR): error against throughput, one panel per noise level, every
    peer setting a point, lsproj's settings a curve, its default marked.
    The best peer setting is flagged where it lies at the edge of its method's grid in that cell
    (no setting on both sides of it along one of its numbers, others equal): the grid must grow there
    before the ratio says what the peer can do. --fit-set names the shapes the defaults were chosen
    on: their cells go into one table, the others (the validation set) into a second.
Usage: scripts/quality-report.py RECORD.json... [--curves SWEEP.json...] [--fit-set A,B,...] [--markdown FILE]
       [--pictures DIR]
docs/thinning-quality.md and perf/pictures/quality-*.png: the command REGENERATE below.
(--curves: records whose fixed-support lsproj rows, m=..., draw lsproj's curve; their other rows are
not used, since they may come from other code.)
"""
import argparse
import collections
import json
import os


# The command that writes docs/thinning-quality.md and its pictures (from the repository's root).
REGENERATE = ("scripts/quality-report.py perf/results/thin-quality-*noise*.json --curves "
              "perf/results/thin-quality-1M-fixed-supports-2026-12-17.json --fit-set camel,fandisk,bull "
              "--markdown docs/thinning-quality.md --pictures perf/pictures")


def load(paths):
    """The rows of the records. Where records hold the same shape, noise level, method and setting,
    the later record's row (by its date) replaces the earlier one's: a re-run after the code
    changed replaces lsproj's rows and the peer settings it ran again, and keeps the others."""
    docs = []
    for p in paths:
        with open(p) as f:
            doc = json.load(f)
        doc["path"] = p
        docs.append(doc)
    docs.sort(key=lambda d: d.get("date", ""))
    cells = {}
    for doc in docs:
        for r in doc["rows"]:
            r["record"] = os.path.basename(doc["path"])
            r["commit"] = doc.get("commit", "")
            r.setdefault("points", doc.get("points", 1000000))
            cells[(r["shape"], r["points"], r["noise_spacings"], r["method"], r["setting"])] = r
    return [cells[key] for key in sorted(cells)], docs


def short_name(method):
    """'MeshLab MLS projection (APSS)' -> 'APSS', 'CGAL jet_smooth_point_set' -> 'CGAL jet'."""
    if "(" in method:
        return method[method.index("(") + 1:method.index(")")]
    words = method.split()
    return words[0] + " " + words[1].split("_")[0] if len(words) > 1 else method


def numbers(setting):
    """The numbers of a peer setting: 'k=48/3' -> (48.0, 3.0), 'r=4.5' -> (4.5,)."""
    return tuple(float(v) for v in setting.split("=", 1)[-1].split("/"))


# The smallest value a number can take ("passes": one pass of bilateral smoothing): a best setting
# there is not at an edge the grid could grow past.
FLOORS = {"passes": 1.0}


def number_names(setting):
    """'k=48/3' -> ('k', 'passes'), 'r=4.5' -> ('r',), 's=6' -> ('s',)."""
    first = setting.split("=", 1)[0]
    return (first, "passes") if "/" in setting else (first,)


def grid_edge(best, peers):
    """Which of the best setting's numbers lie at its method's grid edge in the cell ('' if none):
    along each, among the method's settings equal to it in the other numbers, none smaller or none
    larger (a number at its floor needs only a larger one)."""
    mine = numbers(best["setting"])
    grid = [numbers(r["setting"]) for r in peers if r["method"] == best["method"]]
    names = number_names(best["setting"])
    edge = []
    for d in range(len(mine)):
        line = [g[d] for g in grid if len(g) == len(mine) and all(g[e] == mine[e] for e in range(len(mine)) if e != d)]
        low_ok = min(line) < mine[d] or FLOORS.get(names[d]) == mine[d]
        if not (low_ok and mine[d] < max(line)):
            edge.append(names[d])
    return ", ".join(edge)


def table(rows):
    by = collections.defaultdict(list)
    for r in rows:
        by[(r["shape"], r["points"], r["noise_spacings"])].append(r)
    out = ["| shape | points | noise (spacings) | input error | lsproj default | points/s | best peer | at its grid's edge | its error | its points/s | error ratio | speed ratio |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    worst = None
    edges = cells = 0
    per_level = collections.defaultdict(list)  # noise -> (speed ratio, lsproj points/s)
    for (shape, points, noise), rs in sorted(by.items()):
        inp = next((r for r in rs if r["method"] == "input"), None)
        default = next((r for r in rs if r["method"] == "lsproj" and r["setting"] == "default"), None)
        # Probes (perf/sphere_probe.hpp) are experiments on lsproj's side, not peers.
        peers = [r for r in rs if r["method"] not in ("input", "lsproj") and not r["method"].startswith("probe")]
        if not default or not peers:
            continue
        best = min(peers, key=lambda r: r["error"])
        edge = grid_edge(best, peers)
        edges += bool(edge)
        cells += 1
        ratio = default["error"] / best["error"]
        speed = default["points_per_second"] / best["points_per_second"]
        worst = ratio if worst is None else max(worst, ratio)
        # A speed ratio is only shown between rows of one run (the machine is shared and noisy).
        speed_text = f"{speed:.2f}" if best["record"] == default["record"] else "(other runs)"
        if best["record"] == default["record"]:
            per_level[(points, noise)].append((speed, default["points_per_second"]))
        out.append(f"| {shape} | {points:,} | {noise:g} | {inp['error']:.3e} | {default['error']:.3e} | {default['points_per_second']:,.0f} | "
                   f"{short_name(best['method'])} {best['setting']} | {edge or 'no'} | {best['error']:.3e} | {best['points_per_second']:,.0f} | "
                   f"{ratio:.3f} | {speed_text} |")
    if worst is not None:
        out.append("")
        out.append(f"Largest error ratio (lsproj default / most accurate peer setting): {worst:.3f}. "
                   f"Cells whose best peer setting is at its grid's edge: {edges} of {cells}.")
    if per_level:
        out.append("")
        out.append("| points | noise (spacings) | speed ratio, lowest – highest | lsproj points/s, lowest – highest |")
        out.append("| --- | --- | --- | --- |")
        for (points, noise), v in sorted(per_level.items()):
            out.append(f"| {points:,} | {noise:g} | {min(x[0] for x in v):.2f} – {max(x[0] for x in v):.2f} | "
                       f"{min(x[1] for x in v):,.0f} – {max(x[1] for x in v):,.0f} |")
    return "\n".join(out)


def header(rows, docs):
    """Where each row of the table comes from: every record that still supplies a row."""
    used = collections.defaultdict(set)
    for r in rows:
        if r["method"] != "input":
            used[r["record"]].add((r["shape"], r["points"], r["noise_spacings"]))
    out = ["# Thinning real shapes against the peers", "",
           "Generated from the records below by `" + REGENERATE + "`; do not edit by hand.", "",
           "Each mesh is sampled at N points uniformly by area, with Gaussian noise of σ = k × √(area/N) along the",
           "true normal. The error is the mean exact point-to-triangle distance divided by the mesh's bounding-box",
           "diagonal. Throughput is end to end for lsproj (index, noise estimate and thinning) and the peers' own",
           "call, on 2 threads (MeshLab: its whole process, on one thread). \"Best peer\" is the most accurate of",
           "the peer settings measured in the cell: CGAL `jet_smooth_point_set` (k neighbours) and",
           "`bilateral_smooth_point_set` (k/passes), PCL `MovingLeastSquares` order 2 (r spacings), MeshLab's",
           "APSS and RIMLS projections (filter scale s); each record's command gives its grid, and `grow=N` runs",
           "up to N settings beyond a best setting at its grid's edge. The ratios are lsproj's default over that",
           "setting, error (lower is better) and points/s (higher is better), both from the same run. A later",
           "record replaces the rows of the settings it ran again (`scripts/cgal-meshes.sh` fetches the meshes;",
           "`scripts/peers.sh` installs CGAL, PCL and MeshLab).",
           "Records made on different machines (the kernels column: the widest instruction set lsproj's kernels",
           "had there) give points/s that compare only within a record.", "",
           "| record | commit | date | kernels | command | cells it supplies rows to |",
           "| --- | --- | --- | --- | --- | --- |"]
    for doc in docs:
        name = os.path.basename(doc["path"])
        if name not in used:
            continue
        cells = sorted(used[name])
        shapes = sorted({c[0] for c in cells})
        sizes = sorted({c[1] for c in cells})
        levels = sorted({c[2] for c in cells})
        out.append(f"| `{name}` | {doc.get('commit', '')} | {doc.get('date', '')[:10]} | {doc.get('kernels', '')} | "
                   f"`{doc.get('command', '')}` | "
                   f"{len(cells)} ({', '.join(shapes)}; {', '.join(f'{n:,}' for n in sizes)} points; "
                   f"noise {', '.join(f'{l:g}' for l in levels)}) |")
    return "\n".join(out) + "\n"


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
    ap.add_argument("--fit-set", default="")
    ap.add_argument("--markdown")
    ap.add_argument("--pictures")
    a = ap.parse_args()
    rows, docs = load(a.records)
    fit = {s for s in a.fit_set.split(",") if s}
    if fit:
        others = sorted({r["shape"] for r in rows} - fit)
        text = (header(rows, docs) + "\n## Fit set (" + ", ".join(sorted(fit)) + ")\n\n" +
                "The shapes a change to the defaults is chosen on.\n\n" +
                table([r for r in rows if r["shape"] in fit]) +
                "\n\n## Validation set (" + ", ".join(others) + ")\n\n" +
                "A change is kept only where these do not get worse. The defaults in the code today were tuned on "
                "these shapes as well (docs/fit.md), so the split holds for the choices made from 2026-12-25 on; "
                "shapes no choice has looked at (cow, lion-head, nefertiti) are in the records of "
                "docs/notes/2026-12-25-noise-estimate-small-clouds.md.\n\n" +
                table([r for r in rows if r["shape"] not in fit]))
    else:
        text = header(rows, docs) + "\n" + table(rows)
    if a.pictures:
        text += ("\n\nPictures: `perf/pictures/quality-<shape>.png`, error against throughput per noise level; "
                 "lsproj's curve of fixed supports (m = 32 … 512, h = 0.7 × the median distance to the m-th nearest point, as the default's rule sets it "
                 "for that m) from " + ", ".join(f"`{os.path.basename(c)}`" for c in a.curves) + "; a peer setting "
                 "that a later record did not run again keeps the throughput of the run it was measured in.")
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    if a.pictures:
        curves = [r for r in load(a.curves)[0] if r["method"] == "lsproj" and r["setting"].startswith("m=")]
        pictures([r for r in rows + curves if r["points"] == 1000000], a.pictures)


if __name__ == "__main__":
    main()
