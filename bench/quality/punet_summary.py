#!/usr/bin/python3
# punet_summary.py: PU-Net cells won against our bilateral, per experiment and parameter set.
"""Usage: /usr/bin/python3 bench/quality/punet_summary.py REF_EXP EXP [EXP...]
       /usr/bin/python3 bench/quality/punet_summary.py --levels OURS_EXP REF_EXP [PEER_EXP...]
For every (experiment, filter, parameters) of the denoise rows of EXP, counts the PU-Net cells
where its surface RMSE is below the better of the bilateral rows of REF_EXP (iterations 2, 3),
the geometric mean of the ratio, the worst cell, and the cells worse than the noisy input.
Prints a Markdown table.
--levels: the table of the learned-denoiser literature, one cell per noise level: the mean over
the 20 shapes of each filter's surface RMSE and Chamfer distance (x 1e-3), for the default
denoise rows of OURS_EXP, the better bilateral row of REF_EXP and the CGAL rows of each PEER_EXP
(jet, and the bilateral at each cell's best angle), with the cells denoise wins against each."""
import csv
import math
import os
import sys

CSV = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results.csv")


def summary(ref, exps):
    """Markdown lines of the table."""
    rows = list(csv.DictReader(open(CSV, newline="")))
    bil, noisy = {}, {}
    for r in rows:
        if r["exp"] == ref and r["filter"] == "bilateral":
            bil[r["case"]] = min(bil.get(r["case"], 1e9), float(r["surf"]))
        if r["filter"] == "noisy":
            noisy[r["case"]] = float(r["surf"])
    groups = {}
    for r in rows:
        if r["exp"] in exps and r["filter"] == "denoise" and r["case"] in bil:
            groups.setdefault((r["exp"], r["params"]), {})[r["case"]] = float(r["surf"])
    out = ["| experiment | parameters | cells won | geo-mean ratio | worst cell (ratio) | "
           "worse than noisy |", "|---|---|---|---|---|---|"]
    for (exp, params), cells in groups.items():
        ratios = {c: v / bil[c] for c, v in cells.items()}
        won = sum(x < 1.0 for x in ratios.values())
        geo = math.exp(sum(math.log(x) for x in ratios.values()) / len(ratios))
        worst = max(ratios, key=ratios.get)
        bad = sum(v > noisy[c] for c, v in cells.items())
        out.append(f"| {exp} | {params or '-'} | {won}/{len(cells)} | {geo:.3f} | "
                   f"{worst} ({ratios[worst]:.2f}) | {bad} |")
    return out


def best_by_case(rows, keep):
    """case -> the row of least surface RMSE among the rows keep() accepts."""
    best = {}
    for r in rows:
        if keep(r) and (r["case"] not in best or float(r["surf"]) < float(best[r["case"]]["surf"])):
            best[r["case"]] = r
    return best


def levels(ours, ref, peers):
    """Markdown lines: per noise level, each filter's mean surface RMSE and Chamfer distance."""
    rows = list(csv.DictReader(open(CSV, newline="")))
    filters = [("noisy input", best_by_case(rows, lambda r: r["exp"] == ours and r["filter"] == "noisy")),
               ("denoise (defaults)", best_by_case(
                   rows, lambda r: r["exp"] == ours and r["filter"] == "denoise")),
               ("our bilateral, better of 2 / 3 iterations", best_by_case(
                   rows, lambda r: r["exp"] == ref and r["filter"] == "bilateral"))]
    for exp in peers:
        for filt, label in (("cgal-jet", "CGAL jet k=30"), ("cgal-bilat", "CGAL bilateral k=30")):
            best = best_by_case(rows, lambda r, e=exp, f=filt: r["exp"] == e and r["filter"] == f
                                and r["params"].split()[0] == "k=30")
            if best:
                orient = next(iter(best.values()))["params"].split()[-1] if filt == "cgal-bilat" else ""
                extra = {"gt": ", true normals, best angle per cell",
                         "mst": ", MST-oriented normals, best angle per cell"}.get(orient, "")
                filters.append((label + extra, best))
    ourrows = filters[1][1]
    lv = sorted({c.rsplit("_", 1)[1] for c in ourrows})
    head = "| filter | " + " | ".join(f"{x[1]} % surf | {x[1]} % Chamfer" for x in lv)
    out = [head + " | cells denoise wins (surf) |", "|---|" + "---|---|" * len(lv) + "---|"]
    for label, best in filters:
        cells = []
        for x in lv:
            cs = [c for c in ourrows if c.endswith("_" + x) and c in best]
            for key in ("surf", "chamfer"):
                cells.append(f"{1e3 * sum(float(best[c][key]) for c in cs) / len(cs):.3f}"
                             if cs else "-")
        both = [c for c in ourrows if c in best]
        won = sum(float(ourrows[c]["surf"]) < float(best[c]["surf"]) for c in both)
        wins = "-" if best is ourrows else f"{won}/{len(both)}"
        out.append(f"| {label} | " + " | ".join(cells) + f" | {wins} |")
    return out


def main():
    if sys.argv[1] == "--levels":
        print("\n".join(levels(sys.argv[2], sys.argv[3], sys.argv[4:])))
    else:
        print("\n".join(summary(sys.argv[1], sys.argv[2:])))


if __name__ == "__main__":
    sys.exit(main())
