#!/usr/bin/env bash
# Streaming subdivision at scale (issue 5; the paper's Table 3 redone): one scene rendered with
# "render.subdivide" k = K0..K1 (each tet split into 8^k children while streaming, never stored) on
# P ranks -> cells, seconds per frame (without the read) and per stage, peak RSS per rank, and a
# least-squares fit seconds = a + b * cells.
#
#   scripts/bench-scale.sh [--out DIR] [SCENE]   env: KS ("0 1 2 3 4"), NP (2), PASSES (49),
#                                                SIZE (512x512)
#   scripts/bench-scale.sh [--out DIR] --billion   past 1 G tets: scenes/generated_blobs.json on a
#                                    generated 70^3-cube box (2.06 M tets, made once in the results
#                                    folder), KS "0 1 2 3" (k = 3: 1.05 G tets)
# Results (scale.csv, scenes, timings, images, logs) go to DIR, else $PBVR_RESULTS/bench-scale, else
# build/results/bench-scale (scripts/results-dir.sh).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-scale "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
OUT=$RESULTS
if [ "${1:-}" = "--billion" ]; then
  [ -f "$OUT/blobs70.vtu" ] || /usr/bin/python3 scripts/make-test-mesh.py "$OUT/blobs70.vtu" 70
  /usr/bin/python3 - "$OUT" > "$OUT/blobs70.json" <<'PY'
import json, os, sys
s = json.load(open("scenes/generated_blobs.json"))
s["mesh"] = os.path.abspath(os.path.join(sys.argv[1], "blobs70.vtu"))
print(json.dumps(s))
PY
  set -- "$OUT/blobs70.json"
  KS=${KS:-"0 1 2 3"}
fi
SCENE=${1:-scenes/lox_post_tet.json}
KS=${KS:-"0 1 2 3 4"}; NP=${NP:-2}; PASSES=${PASSES:-49}; SIZE=${SIZE:-512x512}
[ -x build/pbvr ] || { bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" >/dev/null; }
source scripts/mpi-env.sh "$NP"
bash scripts/warm-kernels.sh "$NP"  # the machine's first kernel compile is no frame's
scene_dir=$(cd "$(dirname "$SCENE")" && pwd)
csv="$OUT/scale.csv"
echo "subdivide,cells,visible_parent_cells,frame_s,generate_s,setup_s,composite_s,particles,peak_rss_mb_max" > "$csv"
for k in $KS; do
  sc="$OUT/scene_k$k.json"
  /usr/bin/python3 - "$SCENE" "$scene_dir" "$k" "$PASSES" > "$sc" <<'PY'
import json, os, sys
s = json.load(open(sys.argv[1]))
s["mesh"] = os.path.join(sys.argv[2], s["mesh"])
s.setdefault("render", {})["subdivide"] = int(sys.argv[3])
s["render"]["passes"] = int(sys.argv[4])
print(json.dumps(s))
PY
  t="$OUT/timings_k$k.json"
  rm -f "$OUT"/rss_k"$k".*
  mpirun --bind-to none -np "$NP" sh -c "/usr/bin/time -f %M -o $OUT/rss_k$k.\$OMPI_COMM_WORLD_RANK \
    build/pbvr render $sc -o $OUT/k$k.png --size $SIZE --timings $t" 2> "$OUT/k$k.log"
  /usr/bin/python3 - "$t" "$k" "$OUT" >> "$csv" <<'PY'
import glob, json, sys
t = json.load(open(sys.argv[1])); s = t["stages_seconds"]; k = sys.argv[2]
mx = lambda n: s[n]["max"] if n in s else 0.0
frame = t["frame_seconds"]  # wall after the read, slowest rank
rss = max(int(open(f).read().split()[-1]) for f in glob.glob(f"{sys.argv[3]}/rss_k{k}.*")) / 1024
visible = t["mesh_cells"] - t["cells_culled_transfer_function"]
print(f'{k},{t["cells"]},{visible},{frame:.3f},{mx("generate+project"):.3f},{mx("setup"):.3f},'
      f'{mx("composite+average"):.3f},{t["particles"]},{rss:.0f}')
PY
  tail -1 "$csv"
done
/usr/bin/python3 - "$csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
x = [float(r["cells"]) for r in rows]; y = [float(r["frame_s"]) for r in rows]
n = len(x)
if n >= 2:
    mx, my = sum(x) / n, sum(y) / n
    sxx = sum((a - mx) ** 2 for a in x); sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
    b = sxy / sxx; a = my - b * mx
    ss = sum((yy - my) ** 2 for yy in y); res = sum((yy - a - b * xx) ** 2 for xx, yy in zip(x, y))
    r2 = 1 - res / ss if ss > 0 else 1.0
    print(f"fit: frame_s = {a:.3f} + {b * 1e9:.3f} ns * cells  (R^2 = {r2:.4f}); {1 / b / 1e6:.1f} M cells/s")
PY
