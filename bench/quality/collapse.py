#!/usr/bin/python3
# collapse.py: how far the MCM base moves the points against the noise, on the bench clouds.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/collapse.py [--neighbors K]

For each cloud, the two readings of the collapse checks, from the report of a default
`denoise` run whose thresholds are set too high to fire (`--mcm-collapse 1000
--output-collapse 1000`), each over the input's noise estimate (the `noise` of the report and
of `simfilter info`):
  base    the median distance from a point to its first-pass MCM base (DenoiseParams::
          mcm_collapse, 1.25, compares it)
  output  the median distance from a point's input to its first pass's output, on the MCM base
          (DenoiseParams::output_collapse, 0.72, compares it)
and the base the run took with both checks off (`mcm`: the readings apply; `bilateral`: MCM
stopped early or the input has thin walls, and neither check runs). Noise alone moves a point
by 0.674 of its deviation at the median. Clouds: the 100k synthetic shapes at 0.05-1 % noise,
PCPNet 100k at 1-3 %, the PU-Net chair and five others at 1-3 %, and the real scans of the data
folder. --neighbors K: every run at the ball of K neighbours (the CLI's --neighbors; default
30, the CLI's default)."""
import json
import os
import subprocess
import sys
import tempfile

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")

SCANS = ("stanford-bunny-scans/bun000.ply", "stanford-bunny-scans/bun045.ply",
         "stanford-bunny-zipper/bun_zipper.ply", "cgal-data/b9_training.ply",
         "cgal-data/anchor_dense.off", "pdal-testdata/autzen_trim.las",
         "pcl-data/table_scene_mug_stereo_textured.pcd",
         "pcl-data/milk_cartoon_all_small_clorox.pcd")


def reading(path, tmp, k):
    out = os.path.join(tmp, "out.xyz")
    rep = json.loads(subprocess.run([CLI, "--json", "denoise", path, "-o", out, "--mcm-collapse",
                                     "1000", "--output-collapse", "1000", "--neighbors", str(k)],
                                    check=True,
                                    capture_output=True, text=True).stdout)
    return rep.get("mcm_collapse_reading", 0.0), rep.get("output_collapse_reading", 0.0), rep["base"]


def main():
    k = int(sys.argv[sys.argv.index("--neighbors") + 1]) if "--neighbors" in sys.argv else 30
    print("cloud                      base   output  base taken")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [H.synthetic_case(s, 100000, nf, tmp) for s in ("cube", "cylinder", "sphere", "plate")
                 for nf in (0.0005, 0.001, 0.0025, 0.005, 0.01)]
        cases += [H.real_case(f"boulch-pcpnet-shapes/{s}.xyz", nf, tmp)
                  for s in ("cube100k", "fandisk100k", "armadillo100k") for nf in (0.01, 0.02, 0.03)]
        cases += [H.real_case(f"punet-mc5k/{s}.xyz", nf, tmp)
                  for s in ("chair", "duck", "eight", "moai", "camel", "cow") for nf in (0.01, 0.02, 0.03)]
        clouds = [(c.name, c.paths["xyz"]) for c in cases]
        clouds += [(os.path.basename(p), os.path.join(H.DATA, p)) for p in SCANS
                   if os.path.exists(os.path.join(H.DATA, p))]
        for name, path in clouds:
            b, o, base = reading(path, tmp, k)
            print(f"{name:24s} {b:7.3f} {o:7.3f}   {base}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
