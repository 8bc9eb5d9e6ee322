#!/bin/bash
# tiles.sh: the OpenCL ball kernels on tiles (the default) against their per-point forms.
# Usage (from the repository root, after building build/simfilter):
#   bash bench/throughput/tiles.sh [CLOUD...]   (default: PCPNet cube100k and fandisk100k)
# For each cloud, 3 rounds of one tiled and one per-point run (`--opencl-tiles 1` / `0`), in
# turn so that a shared machine's drift falls on both; prints each run's total and the MCM stage
# (MCM steps or the bilateral base's steps), normals and frames device seconds, and whether the
# two outputs are the same bytes. SIMFILTER_BIN overrides the binary.
set -euo pipefail
BIN=${SIMFILTER_BIN:-build/simfilter}
DATA=${DATA:-../shared/data}
[ $# -gt 0 ] || set -- "$DATA/boulch-pcpnet-shapes/cube100k.xyz" \
  "$DATA/boulch-pcpnet-shapes/fandisk100k.xyz"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for f in "$@"; do
  for round in 1 2 3; do
    for t in 1 0; do
      "$BIN" --json -q denoise "$f" -o "$TMP/out_$t.ply" --backend opencl --opencl-tiles "$t" |
        /usr/bin/python3 -c '
import json, sys
d = json.load(sys.stdin)
st = {s["name"]: s["device_seconds"] for s in d["stages"]}
name, rnd, tiles = sys.argv[1:4]
dev = "  ".join("%s %.3f" % (k, st.get(k, 0)) for k in ("mcm", "normals", "frames"))
print("%-16s round %s tiles %s  total %.3f s  %s  (%s base)"
      % (name, rnd, tiles, d["total_seconds"], dev, d["base"]))' "$(basename "$f")" "$round" "$t"
    done
    cmp -s "$TMP/out_1.ply" "$TMP/out_0.ply" && echo "  outputs: same bytes" || echo "  outputs DIFFER"
  done
done
