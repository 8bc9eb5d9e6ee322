#!/usr/bin/python3
"""compare_binaries.py: two `simfilter` binaries (an old and a new build) on the same clouds,
`denoise --backend opencl` at the defaults, interleaved run by run (old, new, old, new...) so
that the machine's load hits both alike. Prints per run and as medians: wall seconds, CPU
seconds (user + system, all threads), peak RSS, the similarity stage's host and OpenCL device seconds,
the load average before the run, the new/old ratios of the same run, and whether the two
outputs are byte-identical.

  compare_binaries.py OLD NEW [--clouds A.ply,B.ply] [--runs 3] [--out DIR] [--extra "ARGS"]
"""
import argparse
import filecmp
import json
import os
import re
import statistics
import subprocess
import time


def run(binary, cloud, out, extra):
    cmd = ["/usr/bin/time", "-v", binary, "--json", "-q", "denoise", cloud, "-o", out,
           "--backend", "opencl"] + extra
    load = os.getloadavg()[0]
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        raise SystemExit(f"{binary} failed on {cloud}: {p.stderr[-2000:]}")
    cpu = sum(float(x) for x in
              re.findall(r"(?:User|System) time \(seconds\): ([0-9.]+)", p.stderr))
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    rss = int(m.group(1)) / 1024.0 if m else float("nan")
    rep = json.loads([ln for ln in p.stdout.splitlines() if ln.startswith("{")][-1])
    st = {s["name"]: s for s in rep["stages"]}
    return {"wall": wall, "cpu": cpu, "rss": rss, "load": load, "sim": st["similarity"]["seconds"],
            "sim_dev": st["similarity"]["device_seconds"]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--clouds", default="build/throughput/block_1e6.ply")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", default="build/throughput")
    ap.add_argument("--extra", default="")
    a = ap.parse_args()
    extra = a.extra.split()
    for cloud in a.clouds.split(","):
        name = os.path.splitext(os.path.basename(cloud))[0]
        res = {"old": [], "new": []}
        outs = {k: os.path.join(a.out, f"cmp_{name}_{k}.ply") for k in res}
        for r in range(a.runs):
            for k, b in (("old", a.old), ("new", a.new)):
                m = run(b, cloud, outs[k], extra)
                res[k].append(m)
                print(f"{name} run {r + 1} {k}: wall {m['wall']:.2f} cpu {m['cpu']:.2f} "
                      f"rss {m['rss']:.0f} MiB "
                      f"similarity {m['sim']:.2f} (dev {m['sim_dev']:.2f}) load {m['load']:.2f}",
                      flush=True)
            o, n = res["old"][-1], res["new"][-1]
            print(f"{name} run {r + 1} new/old: wall {n['wall'] / o['wall']:.3f} "
                  f"similarity dev {n['sim_dev'] / o['sim_dev']:.3f}", flush=True)
        same = filecmp.cmp(outs["old"], outs["new"], shallow=False)
        for k in res:
            med = {f: statistics.median(m[f] for m in res[k]) for f in res[k][0]}
            print(f"{name} median {k}: wall {med['wall']:.2f} cpu {med['cpu']:.2f} "
                  f"rss {med['rss']:.0f} MiB similarity "
                  f"{med['sim']:.2f} (dev {med['sim_dev']:.2f}) loads "
                  + "/".join(f"{m['load']:.1f}" for m in res[k]))
        ratios = [n[f] / o[f] for o, n in zip(res["old"], res["new"]) for f in ("sim_dev",)]
        walls = [n["wall"] / o["wall"] for o, n in zip(res["old"], res["new"])]
        print(f"{name} same-run new/old (median): similarity dev {statistics.median(ratios):.3f}, "
              f"wall {statistics.median(walls):.3f}; outputs byte-identical: {same}", flush=True)


if __name__ == "__main__":
    main()
