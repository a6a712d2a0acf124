#!/usr/bin/env bash
# Accuracy against ray casting (issue 4; the paper's Figs. 5-7): for each scene, E of eq. 17 against
# `pbvr raycast` and seconds per frame, for pixel superimposing with L passes and for sub-pixel
# processing at levels 1-7 -> CSV + log-log plot of E against time. Superimposing runs with
# stratified passes (the default) and with independent passes, so the variance reduction is judged
# at equal time. Usage: scripts/bench-accuracy.sh [--out DIR] [SCENE...]
# Results (accuracy.csv, accuracy.png, images, logs) go to DIR, else $PBVR_RESULTS/bench-accuracy,
# else build/results/bench-accuracy (scripts/results-dir.sh).
# env: SIZE (256), RAYS (1), LS (pass counts), SUBPIXEL (1: levels 1-7)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-accuracy "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SIZE=${SIZE:-256}; RAYS=${RAYS:-1}; OUT=$RESULTS
LS=${LS:-"1 4 9 16 25 36 49 64 100 144 256 1024"}
[ -x build/pbvr ] || { bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" >/dev/null; }
# The generated mesh and a copy of its scene live in the results directory, never in scenes/.
[ -f "$OUT/generated_blobs.vtu" ] || /usr/bin/python3 scripts/make-test-mesh.py "$OUT/generated_blobs.vtu"
cp scenes/generated_blobs.json "$OUT/generated_blobs.json"
if [ $# -eq 0 ]; then
  set -- "$OUT/generated_blobs.json"
  for s in lox_post_tet bluntfin_tet combustor_hex svfsi_pipe_flow_tet; do
    [ -f "../shared/data/README.md" ] && set -- "$@" "scenes/$s.json"
  done
fi
scenes_given=("$@"); set --
for arg in "${scenes_given[@]}"; do
  if [ "$arg" -ef scenes/generated_blobs.json ]; then set -- "$@" "$OUT/generated_blobs.json"; else set -- "$@" "$arg"; fi
done
export POCL_MAX_PTHREAD_COUNT=${POCL_MAX_PTHREAD_COUNT:-$(nproc)}
csv="$OUT/accuracy.csv"
echo "scene,method,passes,level,seconds,E,PSNR" > "$csv"
frame_seconds() {  # seconds of one frame without the file read
  /usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["frame_seconds"])' "$1"
}
for scene in "$@"; do
  name=$(basename "$scene" .json)
  ref="$OUT/${name}_ref.exr"
  build/pbvr raycast "$scene" -o "$ref" --size "${SIZE}x${SIZE}" --rays-per-pixel "$RAYS" 2> "$OUT/${name}_raycast.log"
  cat "$OUT/${name}_raycast.log" >&2
  run() {  # method passes level [pass-sampling]
    local img="$OUT/${name}_$1_$2_$3.exr" t="$OUT/${name}_$1_$2_$3.json"
    build/pbvr render "$scene" -o "$img" --size "${SIZE}x${SIZE}" --passes "$2" --timings "$t" \
      --subpixel-level "$3" --pass-sampling "${4:-stratified}" 2>/dev/null
    read -r _ e _ psnr _ < <(build/pbvr compare "$img" "$ref")
    echo "$name,$1,$2,$3,$(frame_seconds "$t"),$e,$psnr" | tee -a "$csv"
  }
  for L in $LS; do run superimpose "$L" 1; done
  for L in $LS; do run superimpose-independent "$L" 1 independent; done
  if [ "${SUBPIXEL:-1}" = 1 ]; then for l in 1 2 3 4 5 6 7; do run subpixel 1 "$l"; done; fi
done
/usr/bin/python3 scripts/plot-accuracy.py "$csv" "$OUT/accuracy.png"
echo "wrote $csv and $OUT/accuracy.png"
