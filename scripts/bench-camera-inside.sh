#!/usr/bin/env bash
# Camera inside the mesh against the outside view (issue 20): candidates, particles, seconds of
# generate+project and particles/s for lox_post_tet (scenes/lox_post_tet.json) seen from its scene
# camera and from a camera inside the mesh bounds. Usage:
#   scripts/bench-camera-inside.sh [--out DIR] [PBVR_BINARY ...]
# Each binary (default build/pbvr) renders both views, alternately, REPEAT times; a run past
# TIMEOUT seconds is reported as such (a binary without the near-eye refinement can run for hours).
# env: PASSES (20), REPEAT (2), TIMEOUT (300), INSIDE ("0 -5 2.4": the eye), RANKS (1).
set -euo pipefail
source "$(dirname "$0")/results-dir.sh" bench-camera-inside "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "$0")/.."
OUT=$RESULTS
PASSES=${PASSES:-20}
REPEAT=${REPEAT:-2}
TIMEOUT=${TIMEOUT:-300}
INSIDE=${INSIDE:-"0 -5 2.4"}
RANKS=${RANKS:-1}
BINARIES=("$@")
[ ${#BINARIES[@]} -gt 0 ] || BINARIES=(build/pbvr)
source scripts/mpi-env.sh "$RANKS"
# The two scenes, in the results folder, with the mesh path made absolute.
/usr/bin/python3 - "$INSIDE" "$OUT" <<'PY'
import json, os, sys
s = json.load(open("scenes/lox_post_tet.json"))
s["mesh"] = os.path.abspath(os.path.join("scenes", s["mesh"]))
out = sys.argv[2]
json.dump(s, open(f"{out}/outside.json", "w"))
eye = [float(v) for v in sys.argv[1].split()]
s["camera"] = {"position": eye, "focal_point": [eye[0], eye[1] + 10, eye[2]], "view_up": [0, 0, 1], "view_angle": 30}
json.dump(s, open(f"{out}/inside-nobudget.json", "w"))  # for binaries that refuse render.work_budget
s["render"]["work_budget"] = 1e15
json.dump(s, open(f"{out}/inside.json", "w"))
PY
printf '%-28s %-8s %14s %12s %10s %12s %14s\n' binary view candidates particles gen_s Mparticles/s near_children
for ((k = 0; k < REPEAT; ++k)); do
  for bin in "${BINARIES[@]}"; do
    for view in outside inside; do
      scene=$OUT/$view.json
      # A binary that knows render.work_budget renders the inside view with the budget raised.
      if [ "$view" = inside ] && ! "$bin" render --help 2>/dev/null | grep -q -- --work-budget; then
        scene=$OUT/inside-nobudget.json
      fi
      tag=$(basename "$(dirname "$(dirname "$(readlink -f "$bin")")")")_${view}_$k
      t="$OUT/$tag.json"
      rc=0
      timeout "$TIMEOUT" mpirun --bind-to none -np "$RANKS" "$bin" render "$scene" -o "$OUT/$tag.png" \
        --passes "$PASSES" --timings "$t" >/dev/null 2>"$OUT/$tag.err" || rc=$?
      if [ "$rc" != 0 ]; then
        printf '%-28s %-8s %s\n' "$tag" "$view" "exit $rc after at most ${TIMEOUT}s: $(head -c 200 "$OUT/$tag.err")"
        continue
      fi
      /usr/bin/python3 - "$t" "$tag" "$view" <<'PY'
import json, sys
t = json.load(open(sys.argv[1])); s = t["stages_seconds"]
gen = s["generate+project"]["max"]
print(f'{sys.argv[2]:<28} {sys.argv[3]:<8} {t["candidates"]:14d} {t["particles"]:12d} {gen:10.3f} '
      f'{t["particles"] / gen / 1e6 if gen else 0:12.2f} {t.get("near_children", "-")!s:>14}')
PY
    done
  done
done
