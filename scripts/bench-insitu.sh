#!/usr/bin/env bash
# In-situ cost per frame (issue 6): the C++ example examples/insitu_heat (built here against the
# build tree) on NP ranks, in three modes run alternately ROUNDS times:
#   update     UpdateField + Render each frame (the mesh set once)
#   remesh     SetMesh + Render each frame (a fresh mesh setup every time)
#   zero-copy  UpdateField + Render with the float field borrowed (FieldView::borrow, read in place)
# -> insitu.csv (mode, round, frame, set/update seconds, render seconds) and the median per mode
# over frames after the first, and each rank's peak RSS (/usr/bin/time) per mode.
#
#   scripts/bench-insitu.sh [--out DIR]   env: NP (2), SIZE (64: points per axis, 6 (SIZE-1)^3 tets),
#                                         FRAMES (10), PASSES (49), IMAGE (512), ROUNDS (3)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-insitu "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
NP=${NP:-2}; SIZE=${SIZE:-64}; FRAMES=${FRAMES:-10}; PASSES=${PASSES:-49}; IMAGE=${IMAGE:-512}; ROUNDS=${ROUNDS:-3}
source scripts/mpi-env.sh "$NP"
[ -x build/pbvr ] || { echo "bench-insitu: build first (scripts/test.sh or cmake --build build)" >&2; exit 2; }
cmake -S examples -B "$RESULTS/examples-build" -Dpbvr_DIR="$PWD/build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$RESULTS/examples-build" -j"$(nproc)" >/dev/null
bash scripts/warm-kernels.sh "$NP" >/dev/null 2>&1 || true
exe=$RESULTS/examples-build/insitu_heat
every=5; steps=$(( every * FRAMES ))
echo "mode,round,step,setup_seconds,render_seconds" > "$RESULTS/insitu.csv"
: > "$RESULTS/rss.txt"
for round in $(seq 1 "$ROUNDS"); do
  for mode in update remesh zero-copy; do
    flags=(); [ "$mode" = remesh ] && flags=(--remesh); [ "$mode" = zero-copy ] && flags=(--zero-copy)
    mkdir -p "$RESULTS/frames-$mode"
    mpirun --bind-to none -np "$NP" /usr/bin/time -f "rss_kb %M" "$exe" --size "$SIZE" --steps "$steps" \
      --every "$every" --passes "$PASSES" --image "$IMAGE" --out "$RESULTS/frames-$mode" "${flags[@]}" \
      > "$RESULTS/$mode-$round.log" 2> "$RESULTS/$mode-$round.err"
    awk -v m="$mode" -v r="$round" '/^step/ { sub(":", "", $2); print m "," r "," $2 "," ($3 == "set" ? $5 : $5) "," $8 }' \
      "$RESULTS/$mode-$round.log" >> "$RESULTS/insitu.csv"
    grep rss_kb "$RESULTS/$mode-$round.err" | awk -v m="$mode" '{ print m, $2 }' >> "$RESULTS/rss.txt"
  done
done
/usr/bin/python3 - "$RESULTS" <<'PY'
import csv, statistics, sys, collections
d = sys.argv[1]
rows = list(csv.DictReader(open(f"{d}/insitu.csv")))
print(f"{'mode':10s} {'frames':>6s} {'set/update s':>13s} {'render s':>9s} {'total s':>8s}   (medians, frames after the first)")
for m in ("update", "remesh", "zero-copy"):
    r = [x for x in rows if x["mode"] == m and int(x["step"]) > 0]
    s = statistics.median(float(x["setup_seconds"]) for x in r); g = statistics.median(float(x["render_seconds"]) for x in r)
    t = statistics.median(float(x["setup_seconds"]) + float(x["render_seconds"]) for x in r)
    print(f"{m:10s} {len(r):6d} {s:13.4f} {g:9.4f} {t:8.4f}")
rss = collections.defaultdict(list)
for line in open(f"{d}/rss.txt"):
    m, kb = line.split(); rss[m].append(int(kb))
for m, v in rss.items():
    print(f"peak RSS per rank, {m:10s}: max {max(v) / 1024:.1f} MB, median {statistics.median(v) / 1024:.1f} MB")
PY
