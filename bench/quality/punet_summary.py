#!/usr/bin/python3
# punet_summary.py: PU-Net cells won against our bilateral, per experiment and parameter set.
"""Usage: /usr/bin/python3 bench/quality/punet_summary.py REF_EXP EXP [EXP...]
For every (experiment, filter, parameters) of the denoise rows of EXP, counts the PU-Net cells
where its surface RMSE is below the better of the bilateral rows of REF_EXP (iterations 2, 3),
the geometric mean of the ratio, the worst cell, and the cells worse than the noisy input.
Prints a Markdown table."""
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


def main():
    print("\n".join(summary(sys.argv[1], sys.argv[2:])))


if __name__ == "__main__":
    sys.exit(main())
