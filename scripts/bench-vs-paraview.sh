#!/usr/bin/env bash
# pbvr against ParaView 5.11 (issue 21): the same scene on NP ranks, ParaView's pvbatch (projected
# tetrahedra, IceT compositing; scripts/paraview/pv_frame.py) against pbvr (steady frames of one
# `serve` session at L = 16 ... 4096 passes, and a one-shot `render`), each measured in E (eq. 17)
# against `pbvr raycast` (RAYS x RAYS stratified rays per pixel: the pixel's box footprint that a
# PBVR pixel averages over; cached) -> vs-paraview.csv, vs-paraview.md (table), vs-paraview.png (E
# against seconds), images and logs.
# Usage: scripts/bench-vs-paraview.sh [--out DIR] [SCENE.json | gen:TETS ...]
#   no arguments: every scene in scenes/ (the real ones where /work/shared/data is present) and the
#   generated meshes of GENERATED tets (gen:1e6 ... ; scripts/paraview/make_tet_box.py).
# env: NP (2), LS (pass counts, "16 64 256 1024 4096"), REPEAT (2 frames per L; the last counts),
#   PV_FRAMES (4), RAYS (4), ONESHOT_L (256), GENERATED ("1e6 1e7 1e8"), PV_FALLBACK_NP (1: where
#   pvbatch fails on NP ranks, run it on this many instead and say so; empty: no fallback),
#   TARGET_E (2: the error-target runs, with and without tile convergence; empty: none)
# The machine may be shared: every row records the load average when it was measured; scenes are
# run one after the other, pvbatch and pbvr alternating per scene.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-vs-paraview "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd); OUT=$RESULTS
NP=${NP:-2}; LS=${LS:-"16 64 256 1024 4096"}; REPEAT=${REPEAT:-2}; PV_FRAMES=${PV_FRAMES:-4}
RAYS=${RAYS:-4}; ONESHOT_L=${ONESHOT_L:-256}; GENERATED=${GENERATED-"1e6 1e7 1e8"}
PV_FALLBACK_NP=${PV_FALLBACK_NP-1}; TARGET_E=${TARGET_E-2}
PBVR=$ROOT/build/pbvr
[ -x "$PBVR" ] || { bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" --target pbvr >/dev/null; }
source scripts/mpi-env.sh "$NP"
export OMPI_MCA_mpi_yield_when_idle=1

# ParaView's Python modules: the python3-paraview .deb unpacked privately (it conflicts with
# python3-vtk9; /work/shared/notes/environment.md).
PVPY=${PBVR_PARAVIEW_DIR:-$HOME/.cache/pbvr-paraview}
if [ ! -d "$PVPY/usr/lib/python3/dist-packages/paraview" ]; then
  command -v pvbatch >/dev/null && command -v xvfb-run >/dev/null ||
    { echo "bench-vs-paraview: needs pvbatch and xvfb-run: apt-get install --no-install-recommends paraview xvfb xauth" >&2; exit 2; }
  deb=$(mktemp -d)
  (cd "$deb" && apt-get download python3-paraview >/dev/null) ||
    { echo "bench-vs-paraview: apt-get download python3-paraview failed" >&2; exit 2; }
  mkdir -p "$PVPY" && dpkg -x "$deb"/python3-paraview_*.deb "$PVPY" && rm -rf "$deb"
fi
export PYTHONPATH=$PVPY/usr/lib/python3/dist-packages

CACHE=${PBVR_RAYCAST_CACHE:-$ROOT/build/results/raycast-cache}; mkdir -p "$CACHE"
csv="$OUT/vs-paraview.csv"
echo "scene,cells,renderer,mode,ranks,passes,seconds,read_first_seconds,E,load" > "$csv"
load() { cut -d' ' -f1 /proc/loadavg; }
E_of() { "$PBVR" compare "$1" "$2" | awk '{print $2}'; }
row() { echo "$*" | tr ' ' ',' | tee -a "$csv"; }

[ -f scenes/generated_blobs.vtu ] || /usr/bin/python3 scripts/make-test-mesh.py scenes/generated_blobs.vtu
if [ $# -eq 0 ]; then
  set -- scenes/generated_blobs.json
  for s in lox_post_tet bluntfin_tet combustor_hex svfsi_pipe_flow_tet; do
    [ -f "../shared/data/README.md" ] && set -- "$@" "scenes/$s.json"
  done
  for t in $GENERATED; do set -- "$@" "gen:$t"; done
fi

for arg in "$@"; do
  # A scene with an absolute mesh path (pvbatch and the serve requests run elsewhere).
  if [[ $arg == gen:* ]]; then
    tets=${arg#gen:}; name="box_${tets}"; mesh="$OUT/$name.vtu"
    [ -f "$mesh" ] || /usr/bin/python3 scripts/paraview/make_tet_box.py "$mesh" "$tets" ||
      { echo "$name: mesh generation failed (exit $?)" | tee -a "$OUT/failures.txt"; continue; }
    base=scenes/generated_blobs.json
  else
    name=$(basename "$arg" .json); base=$arg
    mesh=$(/usr/bin/python3 -c 'import json,os,sys; p=json.load(open(sys.argv[1]))["mesh"]; print(os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(sys.argv[1])), p)))' "$arg")
  fi
  scene="$OUT/$name.json"
  /usr/bin/python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); s["mesh"]=sys.argv[2]; json.dump(s,open(sys.argv[3],"w"),indent=1)' "$base" "$mesh" "$scene"
  field=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["field"])' "$scene")
  cells=$("$PBVR" info "$mesh" | awk '/^cells:/{print $2}')
  echo "== $name: $cells cells, load $(load)"

  # Reference, cached by scene text, mesh identity and rays.
  key=$( (cat "$scene"; stat -c '%s %Y' "$mesh"; echo "$RAYS") | sha1sum | cut -c1-16)
  ref="$CACHE/${name}_${key}.exr"
  if [ ! -f "$ref" ]; then
    /usr/bin/time -f "raycast %e s" "$PBVR" raycast "$scene" -o "$ref" --rays-per-pixel "$RAYS" 2>&1 | tail -1
  fi

  # ParaView: a 2-piece .pvtu from pbvr's own partition, rewritten for 5.11's reader.
  pv="$OUT/${name}_pv"; mkdir -p "$pv"
  if [ ! -f "$pv/pieces.pvtu" ]; then
    "$PBVR" partition "$mesh" --pieces "$NP" -o "$pv/pbvr.pvtu" --arrays "$field" >/dev/null
    /usr/bin/python3 scripts/paraview/strip_pieces.py "$pv/pbvr.pvtu" "$pv/pieces.pvtu" "$field"
  fi
  pv_run() {  # ranks; a lost X server (xvfb-run -a racing another one for a display) is retried
    local try
    for try in 1 2 3; do
      xvfb-run -a -s "-screen 0 1024x1024x24" mpirun --bind-to none -np "$1" pvbatch --force-offscreen-rendering \
        scripts/paraview/pv_frame.py "$scene" "$pv/pieces.pvtu" "$pv/pv_np$1.png" "$pv/pv_np$1.json" "$PV_FRAMES" \
        > "$pv/pvbatch_np$1.log" 2>&1 && return 0
      grep -q 'bad X server connection' "$pv/pvbatch_np$1.log" || return 1
      echo "$name: pvbatch lost its X server (try $try), again" >&2
    done
    return 1
  }
  pv_row() {  # ranks
    local st rf
    read -r st rf < <(/usr/bin/python3 -c 'import json,sys; t=json.load(open(sys.argv[1])); print(t["steady_frame_seconds"], t["read_first_frame_seconds"])' "$pv/pv_np$1.json")
    row "$name $cells paraview projected-tetra $1 - $st $rf $(E_of "$pv/pv_np$1.png" "$ref") $(load)"
  }
  if pv_run "$NP"; then pv_row "$NP"
  else
    rc=$?
    why=$(grep -ao 'Signal: [A-Z]*' "$pv/pvbatch_np$NP.log" | head -1 || true)
    where=$(grep -aoE 'vtk[A-Za-z]+::[A-Za-z]+' "$pv/pvbatch_np$NP.log" | grep -v 'Python\|ProcessRequest\|Update\|Execute\|CallAlgorithm\|ClientServer\|Session\|ProcessRMI\|ProcessStream\|ProcessOneMessage\|ProcessCommandInvoke' | tail -4 | tr '\n' ' ' || true)
    echo "$name: pvbatch on $NP ranks failed (exit $rc, ${why:-no signal}; in: ${where:-?}), log $pv/pvbatch_np$NP.log" | tee -a "$OUT/failures.txt"
    row "$name $cells paraview failed $NP - - - - $(load)"
    if [ -n "$PV_FALLBACK_NP" ] && [ "$PV_FALLBACK_NP" != "$NP" ]; then
      if pv_run "$PV_FALLBACK_NP"; then pv_row "$PV_FALLBACK_NP"
      else echo "$name: pvbatch on $PV_FALLBACK_NP rank(s) failed too (exit $?)" | tee -a "$OUT/failures.txt"; fi
    fi
  fi

  # pbvr: one serve session, REPEAT frames per L (same camera), the last of each counted.
  req="$OUT/${name}_serve.jsonl"; log="$OUT/${name}_serve_answers.jsonl"
  /usr/bin/python3 - "$LS" "$REPEAT" "$OUT/${name}_pbvr" "$TARGET_E" > "$req" <<'PY'
import json, sys
ls, repeat, prefix, target = sys.argv[1].split(), int(sys.argv[2]), sys.argv[3], sys.argv[4]
print(json.dumps({"output": f"{prefix}_warm.exr", "render": {"passes": 16}}))
for L in ls:
    for r in range(repeat):
        print(json.dumps({"output": f"{prefix}_L{L}.exr", "render": {"passes": int(L)}}))
if target:
    for tiles in (0, 32):
        for r in range(repeat):
            print(json.dumps({"output": f"{prefix}_target{'_tiles' if tiles else ''}.exr",
                              "render": {"passes": 16384, "target_error": float(target), "converged_tiles": tiles}}))
PY
  if ! mpirun --bind-to none -np "$NP" "$PBVR" serve "$scene" < "$req" > "$log" 2> "$OUT/${name}_serve.log"; then
    echo "$name: pbvr serve failed: $(tail -1 "$OUT/${name}_serve.log")" | tee -a "$OUT/failures.txt"
  fi
  /usr/bin/python3 - "$log" "$REPEAT" "$TARGET_E" > "$OUT/${name}_serve_rows.txt" <<'PY'
import json, sys
answers = [json.loads(l) for l in open(sys.argv[1])][2:]  # the ready line and the warm-up frame
repeat = int(sys.argv[2])
for k in range(repeat - 1, len(answers), repeat):
    a = answers[k]
    mode = "serve" if not a.get("target_error") else ("target-tiles" if a.get("tiles") else "target")
    print(a["output"], mode, a["passes"], a["frame_seconds"], a.get("estimated_error", ""))
PY
  while read -r img mode passes sec est; do
    row "$name $cells pbvr $mode $NP $passes $sec - $(E_of "$img" "$ref") $(load)"
    [ "$mode" = serve ] || echo "$name: $mode: estimated E $est" >> "$OUT/target-estimates.txt"
  done < "$OUT/${name}_serve_rows.txt"

  # pbvr one-shot render: read + frame (wall time of the command) and frame_seconds.
  t0=$(date +%s.%N)
  mpirun --bind-to none -np "$NP" "$PBVR" render "$scene" -o "$OUT/${name}_oneshot.exr" --passes "$ONESHOT_L" \
    --timings "$OUT/${name}_oneshot.json" > /dev/null 2>&1
  wall=$(echo "$(date +%s.%N) - $t0" | bc)
  fs=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["frame_seconds"])' "$OUT/${name}_oneshot.json")
  row "$name $cells pbvr render $NP $ONESHOT_L $fs $wall $(E_of "$OUT/${name}_oneshot.exr" "$ref") $(load)"
done
/usr/bin/python3 scripts/paraview/vs_table.py "$csv" "$OUT/vs-paraview.md" "$OUT/vs-paraview.png"
echo "wrote $csv, $OUT/vs-paraview.md, $OUT/vs-paraview.png"
