#!/usr/bin/python3
"""run_throughput.py: end-to-end throughput of `simfilter denoise` (default parameters) on
generated clouds and the largest real files, on each backend, beside the CGAL jet peer.

Every configuration runs --runs times, interleaved (run 1 of every configuration, then run 2...)
so that the machine's load hits them alike; the peer runs inside the same loop on the same
1e6-point cloud, and the ratio is taken run by run. Printed: median wall seconds, median
per-stage seconds (the `--json` report), read+write+startup (wall minus the report's total),
points per second, peak resident memory (/usr/bin/time -v) and bytes per point beyond the input
file's size, and the load average before each run.

  run_throughput.py [--build DIR] [--sizes 1e5,1e6,5e6] [--backends reference,opencl]
                    [--runs 3] [--skip reference:5e6] [--real] [--json OUT.json]
                    [--no-peer] [--no-warmup] [--extra "DENOISE ARGS"]
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
# The two largest real files of the data folder: uncompressed LiDAR tiles.
REAL = ["pdal-testdata/decompressed/las_with_several_extra_byte_bloc.las",
        "pdal-testdata/decompressed/lone-star.las"]


def load():
    return os.getloadavg()[0]


def timed(cmd):
    """Run cmd under /usr/bin/time -v; return (stdout, wall s, peak RSS bytes, rc, stderr).
    The process's CPU seconds (user + system, all threads) are appended to stderr's last line
    as 'cpu=S' by timed_cpu()."""
    t0 = time.monotonic()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    rss = int(m.group(1)) * 1024 if m else 0
    cpu = sum(float(x) for x in re.findall(r"(?:User|System) time \(seconds\): ([0-9.]+)", p.stderr))
    return p.stdout, wall, rss, p.returncode, p.stderr + f"\ncpu={cpu}"


def cpu_of(err):
    m = re.search(r"cpu=([0-9.]+)$", err.strip())
    return float(m.group(1)) if m else float("nan")


def last_json(text):
    for line in reversed(text.strip().splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    return None


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(REPO, "build"))
    ap.add_argument("--work", default=None, help="clouds and outputs (default BUILD/throughput)")
    ap.add_argument("--data", default=os.path.join(REPO, "..", "shared", "data"))
    ap.add_argument("--sizes", default="1e5,1e6,5e6")
    ap.add_argument("--backends", default="reference,opencl")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip", default="", help="backend:size pairs to leave out, comma separated")
    ap.add_argument("--real", action="store_true", help="also run the real LiDAR tiles")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--no-warmup", dest="warmup", action="store_false")
    ap.add_argument("--json", default=None, help="write every run's figures to this file")
    ap.add_argument("--extra", default="", help="extra denoise arguments, space separated")
    a = ap.parse_args()

    simfilter = os.path.join(a.build, "simfilter")
    peer = os.path.join(a.build, "bench", "throughput", "throughput_cgal_jet")
    work = a.work or os.path.join(a.build, "throughput")
    os.makedirs(work, exist_ok=True)
    skip = set(s for s in a.skip.split(",") if s)
    backends = [b for b in a.backends.split(",") if b]

    inputs = []  # (label, path, points)
    for s in [x for x in a.sizes.split(",") if x]:
        n = int(float(s))
        path = os.path.join(work, f"block_{s}.ply")
        if not os.path.exists(path):
            subprocess.run(["/usr/bin/python3", os.path.join(HERE, "make_cloud.py"), str(n), path],
                           check=True)
        inputs.append((s, path, n))
    if a.real:
        for rel in REAL:
            path = os.path.join(a.data, rel)
            if os.path.exists(path):
                inputs.append((os.path.basename(rel), path, None))
            else:
                print(f"# {rel}: absent, skipped", file=sys.stderr)

    configs = []  # (label, path, points, backend)
    for label, path, n in inputs:
        for b in backends:
            if f"{b}:{label}" not in skip:
                configs.append((label, path, n, b))
    peer_input = next((i for i in inputs if i[0] == "1e6"), None)
    use_peer = not a.no_peer and os.path.exists(peer) and peer_input is not None

    # One unreported run per backend on the smallest input first: it fills PoCL's kernel
    # binary cache, so the timed runs measure the filter and not the first compilation.
    if a.warmup and inputs:
        small = min(inputs, key=lambda i: os.path.getsize(i[1]))
        for b in backends:
            _, wall, _, rc, _ = timed([simfilter, "-q", "denoise", small[1], "-o",
                                       os.path.join(work, "warmup.ply"), "--backend", b])
            print(f"# warm-up {small[0]} {b}: {wall:.2f} s, rc {rc}", file=sys.stderr)

    runs = {c: [] for c in configs}
    peer_runs = []
    for r in range(a.runs):
        for c in configs:
            label, path, n, b = c
            out = os.path.join(work, f"out_{label}_{b}.ply")
            cmd = [simfilter, "--json", "-q", "denoise", path, "-o", out, "--backend", b]
            cmd += a.extra.split()
            ld = load()
            stdout, wall, rss, rc, err = timed(cmd)
            rep = last_json(stdout) if rc == 0 else None
            rec = {"run": r, "wall": wall, "cpu": cpu_of(err), "rss": rss, "rc": rc, "load": ld,
                   "report": rep}
            if rc != 0:
                rec["error"] = err.strip().splitlines()[-3:] if err.strip() else []
            runs[c].append(rec)
            stages = {s["name"]: s["seconds"] for s in rep["stages"]} if rep else {}
            print(f"# run {r} {label} {b}: wall {wall:.2f} s, cpu {rec['cpu']:.2f} s, rss {rss / 2**20:.0f} MiB, load "
                  f"{ld:.2f}, rc {rc} " + " ".join(f"{k}={v:.2f}" for k, v in stages.items()),
                  file=sys.stderr, flush=True)
            if rc != 0:
                print("#   " + " | ".join(rec["error"]), file=sys.stderr)
            if use_peer and label == "1e6" and b == backends[-1]:
                ld = load()
                pout = os.path.join(work, "out_1e6_cgal.ply")
                stdout, wall, rss, rc, err = timed([peer, peer_input[1], "-o", pout, "-k", "30"])
                prep = last_json(stdout) if rc == 0 else None
                peer_runs.append({"run": r, "wall": wall, "cpu": cpu_of(err), "rss": rss, "rc": rc,
                                  "load": ld, "report": prep})
                print(f"# run {r} 1e6 cgal_jet: wall {wall:.2f} s, smooth "
                      f"{prep['smooth_seconds'] if prep else float('nan'):.2f} s, load {ld:.2f}",
                      file=sys.stderr, flush=True)

    # ---- summary -----------------------------------------------------------------------
    print(f"{'input':<40} {'backend':<10} {'wall s':>8} {'cpu s':>7} {'io+start':>8} {'Mpt/s':>7} "
          f"{'RSS MiB':>8} {'B/pt>file':>9} {'load':>5}  stages (median s)")
    summary = []
    for c in configs:
        label, path, n, b = c
        ok = [x for x in runs[c] if x["rc"] == 0]
        if not ok:
            print(f"{label:<40} {b:<10} failed: {runs[c][0].get('error')}")
            continue
        npts = ok[0]["report"]["points"]
        names = [s["name"] for s in ok[0]["report"]["stages"]]
        st = {k: med([next((s["seconds"] for s in x["report"]["stages"] if s["name"] == k), None)
                      for x in ok]) for k in names}
        dev = {k: med([next((s["device_seconds"] for s in x["report"]["stages"]
                             if s["name"] == k), None) for x in ok]) for k in names}
        wall = med([x["wall"] for x in ok])
        cpu = med([x.get("cpu") for x in ok])
        io = med([x["wall"] - x["report"]["total_seconds"] for x in ok])
        rss = med([x["rss"] for x in ok])
        fsize = os.path.getsize(path)
        bpp = (rss - fsize) / npts
        lds = "/".join(f"{x['load']:.1f}" for x in ok)
        print(f"{label:<40} {b:<10} {wall:8.2f} {cpu:7.2f} {io:8.2f} {npts / wall / 1e6:7.3f} "
              f"{rss / 2**20:8.0f} {bpp:9.0f} {lds:>5}  " +
              " ".join(f"{k}={v:.2f}" + (f"(dev {dev[k]:.2f})" if dev[k] > 0 else "")
                       for k, v in st.items()))
        summary.append({"input": label, "backend": b, "points": npts, "wall": wall, "cpu": cpu,
                        "io": io,
                        "rss": rss, "file_bytes": fsize, "bytes_per_point_over_file": bpp,
                        "stages": st, "device_stages": dev, "loads": [x["load"] for x in ok]})
    if peer_runs:
        ok = [x for x in peer_runs if x["rc"] == 0]
        sm = med([x["report"]["smooth_seconds"] for x in ok])
        pw = med([x["wall"] for x in ok])
        lds = "/".join(f"{x['load']:.1f}" for x in ok)
        pc = med([x.get("cpu") for x in ok])
        print(f"{'1e6 (CGAL jet_smooth_point_set k=30)':<40} {'peer':<10} {pw:8.2f} {pc:7.2f} "
              f"{'':>8} {1e6 / pw / 1e6:7.3f} {med([x['rss'] for x in ok]) / 2**20:8.0f} "
              f"{'':>9} {lds:>5}  smooth={sm:.2f}")
        for b in backends:
            c = next((c for c in configs if c[0] == "1e6" and c[3] == b), None)
            if not c:
                continue
            pairs = [(x["wall"], p["wall"], p["report"]["smooth_seconds"])
                     for x, p in zip(runs[c], peer_runs) if x["rc"] == 0 and p["rc"] == 0]
            if pairs:
                print(f"ratio 1e6 {b} / CGAL jet, run by run (median): end to end vs end to "
                      f"end {med([s / w for s, w, _ in pairs]):.3f}, end to end vs jet smoothing "
                      f"alone {med([s / j for s, _, j in pairs]):.3f}")
        summary.append({"input": "1e6", "backend": "cgal_jet", "wall": pw, "smooth": sm})
    by = {(s["input"], s["backend"]): s for s in summary}
    for b in backends:
        if ("1e6", b) in by and ("5e6", b) in by:
            print(f"t(5e6)/t(1e6) {b}: {by[('5e6', b)]['wall'] / by[('1e6', b)]['wall']:.2f}")
    if ("1e6", "reference") in by and ("1e6", "opencl") in by:
        print(f"reference/opencl at 1e6: "
              f"{by[('1e6', 'reference')]['wall'] / by[('1e6', 'opencl')]['wall']:.2f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"runs": {f"{c[0]}|{c[3]}": runs[c] for c in configs}, "peer": peer_runs,
                       "summary": summary}, f, indent=1)


if __name__ == "__main__":
    main()
