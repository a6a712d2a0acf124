#!/usr/bin/env bash
# Strong scaling of `pbvr render`: one mesh and scene, rendered on each rank count P.
#
#   scripts/strong-scaling.sh [--out DIR] MESH SCENE P... [-- EXTRA RENDER ARGS]
#   e.g. scripts/strong-scaling.sh mesh.vtu scenes/x.json 1 2 4 -- --size 256x256
#
# MESH replaces the scene's "mesh" (a temporary scene copy with its absolute path). Each P runs
#   mpirun -np P --bind-to none --oversubscribe pbvr render SCENE -o IMG --timings JSON
# with POCL_MAX_PTHREAD_COUNT = max(1, nproc / P). Writes strong-scaling.csv (seconds, max over
# ranks, per stage; total = sum of the pipeline stages' maxima; speed-up and efficiency relative to
# the first P), timings-P.json and strong-scaling.png (scripts/plot-strong-scaling.py) into DIR, else
# $PBVR_RESULTS/strong-scaling, else build/results/strong-scaling (scripts/results-dir.sh).
# Environment: PBVR (default build/pbvr), REPEATS (default 1: the run with the smallest total is
# kept), PYTHON (default /usr/bin/python3, needs matplotlib).
set -euo pipefail

usage() {
  echo "usage: $0 [--out DIR] MESH SCENE P... [-- EXTRA RENDER ARGS]" >&2
  exit 2
}

source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" strong-scaling "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
[[ $# -ge 3 ]] || usage
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mesh=$(realpath -e "$1")
scene=$(realpath -e "$2")
shift 2
ranks=()
while [[ $# -gt 0 && $1 != "--" ]]; do
  [[ $1 =~ ^[1-9][0-9]*$ ]] || { echo "$0: not a rank count: $1" >&2; usage; }
  ranks+=("$1")
  shift
done
[[ ${#ranks[@]} -gt 0 ]] || usage
[[ $# -gt 0 ]] && shift  # the "--"
extra=("$@")

out=$RESULTS
pbvr=${PBVR:-$root/build/pbvr}
repeats=${REPEATS:-1}
python=${PYTHON:-/usr/bin/python3}
[[ -x $pbvr ]] || { echo "$0: no pbvr binary at $pbvr (build it, or set PBVR)" >&2; exit 2; }
tmp=$(mktemp -d /tmp/strong-scaling.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

if [[ $(id -u) -eq 0 ]]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_mpi_yield_when_idle=1
fi

# The scene with "mesh" replaced by the absolute path of MESH.
"$python" - "$scene" "$mesh" "$tmp/scene.json" <<'EOF'
import json, sys
scene = json.load(open(sys.argv[1]))
scene["mesh"] = sys.argv[2]
json.dump(scene, open(sys.argv[3], "w"), indent=2)
EOF

cores=$(nproc)
for p in "${ranks[@]}"; do
  threads=$(( cores / p ))
  (( threads >= 1 )) || threads=1
  best=""
  POCL_MAX_PTHREAD_COUNT=$threads PBVR=$pbvr bash "$root/scripts/warm-kernels.sh" "$p" >&2  # no frame pays the first compile
  for ((r = 1; r <= repeats; ++r)); do
    json="$tmp/timings-$p-$r.json"
    echo "P=$p run $r/$repeats (POCL_MAX_PTHREAD_COUNT=$threads)" >&2
    start=$(date +%s.%N)
    mpirun -np "$p" --bind-to none --oversubscribe -x POCL_MAX_PTHREAD_COUNT="$threads" \
      "$pbvr" render "$tmp/scene.json" -o "$tmp/image-$p.exr" --timings "$json" "${extra[@]}"
    end=$(date +%s.%N)
    "$python" - "$json" "$start" "$end" <<'EOF'
import json, sys
t = json.load(open(sys.argv[1]))
t["wall_seconds"] = float(sys.argv[3]) - float(sys.argv[2])
json.dump(t, open(sys.argv[1], "w"), indent=2)
EOF
    best=$("$python" - "$json" "$best" <<'EOF'
import json, sys
stages = ("read", "setup", "generate+project", "composite+average", "gather", "write")
def total(path):
    s = json.load(open(path))["stages_seconds"]
    return sum(s[k]["max"] for k in stages)
new, old = sys.argv[1], sys.argv[2]
print(new if not old or total(new) < total(old) else old)
EOF
)
  done
  cp "$best" "$out/timings-$p.json"
  if [[ $p != "${ranks[0]}" ]] && ! cmp -s "$tmp/image-${ranks[0]}.exr" "$tmp/image-$p.exr"; then
    echo "warning: the image on $p ranks differs from the image on ${ranks[0]} ranks" >&2
  fi
done

files=()
for p in "${ranks[@]}"; do files+=("$out/timings-$p.json"); done
"$python" - "$out/strong-scaling.csv" "${files[@]}" <<'EOF'
import csv, json, sys
stages = ("read", "setup", "generate+project", "composite", "average", "gather", "write")
pipeline = ("read", "setup", "generate+project", "composite+average", "gather", "write")
rows = []
for path in sys.argv[2:]:
    t = json.load(open(path))
    s = t["stages_seconds"]
    rows.append([t["ranks"]] + [s[k]["max"] for k in stages] + [sum(s[k]["max"] for k in pipeline),
                                                                  t.get("wall_seconds", float("nan"))])
base_p, base_total = rows[0][0], rows[0][len(stages) + 1]
with open(sys.argv[1], "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["ranks", *stages, "total", "speedup", "efficiency", "wall"])
    for r in rows:
        speedup = base_total / r[len(stages) + 1]
        w.writerow([r[0]] + ["%.6f" % v for v in r[1:len(stages) + 2]] +
                   ["%.4f" % speedup, "%.4f" % (speedup * base_p / r[0]), "%.3f" % r[-1]])
EOF
"$python" "$root/scripts/plot-strong-scaling.py" "$out/strong-scaling.csv" "$out/strong-scaling.png"
cat "$out/strong-scaling.csv"
echo "wrote $out/strong-scaling.csv and $out/strong-scaling.png" >&2
