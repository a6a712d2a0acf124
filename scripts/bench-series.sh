#!/usr/bin/env bash
# Time series (issue 22) on NP ranks, rounds alternated:
#   read      a 3-step .pvd made from MESH with a modified field (scripts/make-series.py): the read
#             seconds of each step rendered alone (a full read: `--time K`) against those of steps
#             1 and 2 in one launch (`--time all`: the topology is unchanged, only the field is read)
#             -> series-read.csv (round, mode, step, read stage seconds max over ranks, read_seconds, field_only)
#   movie     a FRAMES-frame orbit movie (360 degrees) of SCENE at IMAGE^2, PASSES passes -> the wall
#             seconds of the launch (read, frames, ffmpeg) and the sum of the frames' seconds -> series-movie.csv
#
#   scripts/bench-series.sh [--out DIR]   env: NP (2), ROUNDS (2), FRAMES (50), PASSES (49), IMAGE (512),
#        MESH (../shared/data/lox_post/lox_post_tet.vtu), FIELD (Momentum), SCENE (scenes/lox_post_tet.json),
#        SKIP_MOVIE (0)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-series "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
NP=${NP:-2}; ROUNDS=${ROUNDS:-2}; FRAMES=${FRAMES:-50}; PASSES=${PASSES:-49}; IMAGE=${IMAGE:-512}
MESH=${MESH:-../shared/data/lox_post/lox_post_tet.vtu}; FIELD=${FIELD:-Momentum}; SCENE=${SCENE:-scenes/lox_post_tet.json}
source scripts/mpi-env.sh "$NP"
[ -x build/pbvr ] || { echo "bench-series: build first (cmake --build build --target pbvr)" >&2; exit 2; }
[ -f "$MESH" ] || { echo "bench-series: no $MESH" >&2; exit 2; }
bash scripts/warm-kernels.sh "$NP" >/dev/null 2>&1 || true
series=$RESULTS/series
[ -f "$series/series.pvd" ] || /usr/bin/python3 scripts/make-series.py "$MESH" "$FIELD" "$series" 3
# The scene of the series: SCENE's keys with the .pvd as its mesh, 1 pass (the read is measured).
/usr/bin/python3 - "$SCENE" "$series" "$PASSES" "$IMAGE" "$FRAMES" <<'PY'
import json, os, sys
scene, series, passes, image, frames = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
s = json.load(open(scene))
s["mesh"] = os.path.join(series, "series.pvd")
s["render"]["passes"] = 1
json.dump(s, open(os.path.join(series, "read.json"), "w"), indent=1)
m = json.load(open(scene))
m["mesh"] = os.path.abspath(os.path.join(os.path.dirname(scene), m["mesh"]))
m["image"]["width"] = m["image"]["height"] = image
m["render"]["passes"] = passes
m["camera_path"] = {"orbit": {"axis": [0, 0, 1], "degrees_per_frame": 360.0 / frames}, "frames": frames}
json.dump(m, open(os.path.join(series, "movie.json"), "w"), indent=1)
PY
extract() {  # timings.json mode round -> csv lines
  /usr/bin/python3 - "$@" <<'PY'
import json, sys
t, mode, rnd = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
for r in t:
    if "frame" not in r: continue
    print("%s,%s,%d,%.4f,%.4f,%s" % (rnd, mode, r["step"], r["stages_seconds"]["read"]["max"], r["read_seconds"],
                                     str(r["field_only"]).lower()))
PY
}
echo "round,mode,step,read_stage_seconds,read_seconds,field_only" > "$RESULTS/series-read.csv"
for round in $(seq 1 "$ROUNDS"); do
  for k in 0 1 2; do
    mpirun --bind-to none -np "$NP" build/pbvr render "$series/read.json" --time "$k" -o "$series/alone_$k.png" \
      --timings "$series/alone_$k.json" 2>> "$RESULTS/log.txt"
    extract "$series/alone_$k.json" alone "$round" | tee -a "$RESULTS/series-read.csv"
  done
  mpirun --bind-to none -np "$NP" build/pbvr render "$series/read.json" --time all -o "$series/all_%d.png" \
    --timings "$series/all.json" 2>> "$RESULTS/log.txt"
  extract "$series/all.json" series "$round" | tee -a "$RESULTS/series-read.csv"
  for k in 0 1 2; do cmp -s "$series/alone_$k.png" "$series/all_$k.png" || echo "warning: step $k differs" >&2; done
done
[ "${SKIP_MOVIE:-0}" = 1 ] && exit 0
echo "round,frames,image,passes,ranks,wall_seconds,sum_frame_seconds" > "$RESULTS/series-movie.csv"
for round in $(seq 1 "$ROUNDS"); do
  start=$(date +%s.%N)
  mpirun --bind-to none -np "$NP" build/pbvr render "$series/movie.json" -o "$RESULTS/orbit.mp4" \
    --timings "$RESULTS/orbit-timings.json" 2>> "$RESULTS/log.txt"
  end=$(date +%s.%N)
  sum=$(/usr/bin/python3 -c 'import json,sys; print("%.3f" % sum(r["frame_seconds"] for r in json.load(open(sys.argv[1]))))' "$RESULTS/orbit-timings.json")
  echo "$round,$FRAMES,$IMAGE,$PASSES,$NP,$(/usr/bin/python3 -c "print('%.3f' % ($end - $start))"),$sum" | tee -a "$RESULTS/series-movie.csv"
done
