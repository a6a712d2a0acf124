#!/usr/bin/env bash
# pbvr against ParaView 5.11 (issue 21): the same scene on NP ranks, ParaView's pvbatch (projected
# tetrahedra, IceT compositing; scripts/paraview/pv_frame.py) against pbvr (steady frames of one
# `serve` session at L = 16 ... 4096 passes, and a one-shot `render`), each measured in E (eq. 17)
# against `pbvr raycast` (RAYS x RAYS stratified rays per pixel: the pixel's box footprint that a
# PBVR pixel averages over; cached) -> vs-paraview.csv, vs-paraview.md (table), vs-paraview.png (E
# against seconds), images and logs.
# Usage: scripts/bench-vs-paraview.sh [--out DIR] [--pbvr BIN] [--reuse DIR] [SCENE.json | gen:TETS ...]
#   no scene arguments: every scene in scenes/ (those with a mesh in /work/shared/data only where it
#   is present) and the generated meshes of GENERATED tets (gen:1e6 ... ; a 2-slab .pvtu written by
#   scripts/paraview/make_tet_box.py into the output folder).
#   --pbvr BIN: the pbvr binary to measure (default build/pbvr).
#   --reuse DIR: re-measure pbvr only: ParaView's rows, the scene files, the generated meshes and the
#     ray-cast references of the earlier run in DIR (its vs-paraview.csv and references.txt) are
#     taken as they are; no pvbatch and no ray cast runs. Scene arguments then select scenes by
#     name (default: every scene of DIR).
# env: NP (2), LS (pass counts, "16 64 256 1024 4096"), REPEAT (2 frames per L; the median of all but the first counts),
#   PV_FRAMES (4; PV_FRAMES_BIG, 1, above BIG_CELLS, 2e6, cells), RAYS (4), ONESHOT_L (256),
#   GENERATED ("1e6 1e7 1e8"), PV_FALLBACK_NP (1: where pvbatch fails on NP ranks, run it on this
#   many instead and say so; empty: no fallback), PV_DATA_PARTITIONS (1: ParaView composites the
#   slab pieces in their own order, UseDataPartitions, instead of redistributing them first, which
#   crashes in 5.11 on several meshes; 0: ParaView's default), TARGET_E (2: the error-target runs,
#   with and without tile convergence; empty: none), PRIO (a command prefix for every measured run,
#   both renderers alike, e.g. "nice -n -5"; empty: none), MEM_LIMIT_GB (10: `ulimit -v` of every
#   pvbatch, pbvr and ray-cast process, so that a run that would exhaust memory fails cleanly; 0:
#   none), REF_FROM (NAME=OTHER ...: use OTHER's ray-cast reference for NAME, for a generated mesh
#   too big to ray cast, a coarser twin; say so), RAYCAST_MAX_CELLS (2e7: above it no ray cast),
#   PV_TIMEOUT, SERVE_TIMEOUT (1800 s each: a pvbatch run or a serve session past it is stopped and
#   reported; the serve frames answered by then count), OPACITY (empty: each scene's own
#   render.opacity; "rays" or "passes": every pbvr frame, the error-target ones included; the serve
#   session's view stays, so its steady frames reuse the first frame's opacity and the one-shot
#   render pays it).
# The machine may be shared: every row records the load average when it was measured; scenes are
# run one after the other, pvbatch and pbvr alternating per scene.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-vs-paraview "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$(pwd); OUT=$RESULTS
NP=${NP:-2}; LS=${LS:-"16 64 256 1024 4096"}; REPEAT=${REPEAT:-2}; PV_FRAMES=${PV_FRAMES:-4}
PV_FRAMES_BIG=${PV_FRAMES_BIG:-1}; BIG_CELLS=${BIG_CELLS:-2e6}
RAYS=${RAYS:-4}; ONESHOT_L=${ONESHOT_L:-256}; GENERATED=${GENERATED-"1e6 1e7 1e8"}
PV_FALLBACK_NP=${PV_FALLBACK_NP-1}; TARGET_E=${TARGET_E-2}; PV_DATA_PARTITIONS=${PV_DATA_PARTITIONS:-1}
PRIO=${PRIO:-}; MEM_LIMIT_GB=${MEM_LIMIT_GB:-10}; REF_FROM=${REF_FROM:-}; RAYCAST_MAX_CELLS=${RAYCAST_MAX_CELLS:-2e7}
PV_TIMEOUT=${PV_TIMEOUT:-1800}; SERVE_TIMEOUT=${SERVE_TIMEOUT:-1800}; OPACITY=${OPACITY:-}
export PV_DATA_PARTITIONS
PBVR=$ROOT/build/pbvr; REUSE=""
scenes=()
while [ $# -gt 0 ]; do
  case $1 in
    --pbvr) [ $# -ge 2 ] || { echo "bench-vs-paraview: --pbvr needs a binary" >&2; exit 2; }; PBVR=$(realpath "$2"); shift 2 ;;
    --reuse) [ $# -ge 2 ] || { echo "bench-vs-paraview: --reuse needs a directory" >&2; exit 2; }; REUSE=$(realpath "$2"); shift 2 ;;
    -*) echo "bench-vs-paraview: unknown option $1" >&2; exit 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
set -- ${scenes[@]+"${scenes[@]}"}
if [ -n "$REUSE" ]; then
  [ -f "$REUSE/vs-paraview.csv" ] && [ -f "$REUSE/references.txt" ] ||
    { echo "bench-vs-paraview: --reuse $REUSE: no vs-paraview.csv and references.txt there (an earlier run's --out)" >&2; exit 2; }
  [ "$REUSE" != "$OUT" ] || { echo "bench-vs-paraview: --reuse DIR and --out must differ (the earlier results stay)" >&2; exit 2; }
fi
if [ ! -x "$PBVR" ]; then
  [ "$PBVR" = "$ROOT/build/pbvr" ] || { echo "bench-vs-paraview: --pbvr $PBVR is not an executable" >&2; exit 2; }
  bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" --target pbvr >/dev/null
fi
source scripts/mpi-env.sh "$NP"
export OMPI_MCA_mpi_yield_when_idle=1
# Every measured process: PRIO and a cap on its address space (a run past it fails, not the machine).
capped() { if [ "$MEM_LIMIT_GB" != 0 ]; then (ulimit -v $((MEM_LIMIT_GB * 1048576)); exec $PRIO "$@"); else $PRIO "$@"; fi; }

if [ -z "$REUSE" ]; then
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
fi

CACHE=${PBVR_RAYCAST_CACHE:-$ROOT/build/results/raycast-cache}; mkdir -p "$CACHE"
csv="$OUT/vs-paraview.csv"; refs="$OUT/references.txt"
echo "scene,cells,renderer,mode,ranks,passes,seconds,read_first_seconds,E,load" > "$csv"
: > "$refs"
load() { cut -d' ' -f1 /proc/loadavg; }
E_of() { [ -f "$2" ] && "$PBVR" compare "$1" "$2" | awk '{print $2}' || echo "-"; }
row() { echo "$*" | tr ' ' ',' | tee -a "$csv"; }
log() { echo "$*" | tee -a "$OUT/failures.txt"; }

if [ -n "$REUSE" ]; then
  if [ $# -eq 0 ]; then set -- $(awk '{print $1}' "$REUSE/references.txt"); fi
else
  [ -f scenes/generated_blobs.vtu ] || /usr/bin/python3 scripts/make-test-mesh.py scenes/generated_blobs.vtu
  if [ $# -eq 0 ]; then
    for s in scenes/*.json; do
      mesh_rel=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["mesh"])' "$s")
      [[ $mesh_rel == *shared/data* ]] && [ ! -f "../shared/data/README.md" ] && continue
      set -- "$@" "$s"
    done
    for t in $GENERATED; do set -- "$@" "gen:$t"; done
  fi
fi

for arg in "$@"; do
  if [ -n "$REUSE" ]; then
    name=$(basename "${arg#gen:}" .json); [[ $arg == gen:* ]] && name="box_${arg#gen:}"
    read -r _ cells ref scene_old < <(awk -v n="$name" '$1 == n' "$REUSE/references.txt") ||
      { echo "bench-vs-paraview: --reuse: $name is not in $REUSE/references.txt" >&2; exit 2; }
    scene="$OUT/$name.json"; cp "$scene_old" "$scene"
    [ "$ref" = "-" ] || [ -f "$ref" ] || { echo "bench-vs-paraview: --reuse: reference $ref of $name is gone" >&2; exit 2; }
    grep "^$name,[^,]*,paraview," "$REUSE/vs-paraview.csv" >> "$csv" || true
    echo "$name $cells $ref $scene" >> "$refs"
    echo "== $name: $cells cells, ParaView's rows and the reference from $REUSE, load $(load)"
  else
    # A scene with an absolute mesh path (pvbatch and the serve requests run elsewhere).
    if [[ $arg == gen:* ]]; then
      tets=${arg#gen:}; name="box_${tets}"; pv="$OUT/${name}_pv"; mesh="$pv/pieces.pvtu"; mkdir -p "$pv"
      [ -f "$mesh" ] || /usr/bin/time -f "$name: mesh written in %e s, %M KB" \
        /usr/bin/python3 scripts/paraview/make_tet_box.py "$mesh" "$tets" "$NP" ||
        { log "$name: mesh generation failed (exit $?)"; continue; }
      base=scenes/generated_blobs.json
    else
      name=$(basename "$arg" .json); base=$arg; pv="$OUT/${name}_pv"; mkdir -p "$pv"
      mesh=$(/usr/bin/python3 -c 'import json,os,sys; p=json.load(open(sys.argv[1]))["mesh"]; print(os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(sys.argv[1])), p)))' "$arg")
    fi
    scene="$OUT/$name.json"
    /usr/bin/python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); s["mesh"]=sys.argv[2]; json.dump(s,open(sys.argv[3],"w"),indent=1)' "$base" "$mesh" "$scene"
    read -r field color_field < <(/usr/bin/python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); print(s["field"], s.get("color_field", ""))' "$scene")
    if [[ $mesh == *.pvtu ]]; then  # the pieces' headers (pbvr info would read the whole mesh)
      cells=$(cd "$(dirname "$mesh")" && for p in $(grep -o 'Source="[^"]*"' "$mesh" | cut -d'"' -f2); do
        head -c 4096 "$p" | grep -ao 'NumberOfCells="[0-9]*"' | head -1 | cut -d'"' -f2; done | paste -sd+ | bc)
    else
      cells=$("$PBVR" info "$mesh" | awk '/^cells:/{print $2}')
    fi
    echo "== $name: $cells cells, load $(load)"

    # Reference, cached by scene text, mesh identity and rays; REF_FROM borrows another scene's.
    other=$(for m in $REF_FROM; do [ "${m%%=*}" != "$name" ] || echo "${m#*=}"; done)
    if [ -n "$other" ]; then
      ref=$(awk -v n="$other" '$1 == n {print $3}' "$refs")
      [ -n "$ref" ] || { log "$name: REF_FROM $other: $other has not run before it"; ref=-; }
      [ "$ref" = - ] || log "$name: E against the ray cast of $other ($ref), not its own (REF_FROM)"
    elif /usr/bin/python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= float(sys.argv[2]) else 1)' "$cells" "$RAYCAST_MAX_CELLS"; then
      key=$( (cat "$scene"; stat -c '%s %Y' "$mesh"; echo "$RAYS") | sha1sum | cut -c1-16)
      ref="$CACHE/${name}_${key}.exr"
      if [ ! -f "$ref" ]; then
        capped /usr/bin/time -f "$name: raycast %e s, %M KB" "$PBVR" raycast "$scene" -o "$ref" --rays-per-pixel "$RAYS" 2>&1 | tail -1 || true
        [ -f "$ref" ] || { log "$name: raycast failed"; ref=-; }
      fi
    else
      log "$name: $cells cells > RAYCAST_MAX_CELLS $RAYCAST_MAX_CELLS: no ray cast (give REF_FROM)"; ref=-
    fi
    echo "$name $cells $ref $scene" >> "$refs"

    # ParaView: NP slab pieces (generated meshes are written as such; split_pieces.py cuts the others).
    if [ ! -f "$pv/pieces.pvtu" ]; then
      /usr/bin/python3 scripts/paraview/split_pieces.py "$mesh" "$pv/pieces.pvtu" "$NP" $field $color_field >/dev/null
    fi
    frames=$PV_FRAMES
    /usr/bin/python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) > float(sys.argv[2]) else 1)' "$cells" "$BIG_CELLS" && frames=$PV_FRAMES_BIG
    pv_run() {  # ranks; a lost X server (xvfb-run -a racing another one for a display) is retried
      local try rc
      for try in 1 2 3; do
        capped xvfb-run -a -s "-screen 0 1024x1024x24" \
          /usr/bin/time -f "pvbatch wall %e s, max RSS %M KB" timeout -k 10 "$PV_TIMEOUT" mpirun --bind-to none -np "$1" pvbatch --force-offscreen-rendering \
          scripts/paraview/pv_frame.py "$scene" "$pv/pieces.pvtu" "$pv/pv_np$1.png" "$pv/pv_np$1.json" "$frames" \
          > "$pv/pvbatch_np$1.log" 2>&1 && return 0
        rc=$?
        grep -q 'bad X server connection' "$pv/pvbatch_np$1.log" || return $rc
        echo "$name: pvbatch lost its X server (try $try), again" >&2
      done
      return 1
    }
    pv_row() {  # ranks
      local st rf
      read -r st rf < <(/usr/bin/python3 -c 'import json,sys; t=json.load(open(sys.argv[1])); print(t["steady_frame_seconds"], t["read_first_frame_seconds"])' "$pv/pv_np$1.json")
      row "$name $cells paraview projected-tetra $1 - $st $rf $(E_of "$pv/pv_np$1.png" "$ref") $(load)"
    }
    pv_failed() {  # ranks exit
      local why where mem
      [ "$2" = 124 ] && why="stopped after PV_TIMEOUT $PV_TIMEOUT s" ||
      why=$(grep -ao 'Signal: [A-Z]*\|std::bad_alloc\|Killed\|Aborted\|Segmentation fault\|out of memory\|Unable to allocate[^.]*' "$pv/pvbatch_np$1.log" | head -1 || true)
      where=$(grep -aoE 'vtk[A-Za-z]+::[A-Za-z]+' "$pv/pvbatch_np$1.log" | grep -v 'Python\|ProcessRequest\|Update\|Execute\|CallAlgorithm\|ClientServer\|Session\|ProcessRMI\|ProcessStream\|ProcessOneMessage\|ProcessCommandInvoke' | tail -4 | tr '\n' ' ' || true)
      mem=$(grep -ao 'max RSS [0-9]* KB' "$pv/pvbatch_np$1.log" | tail -1 || true)
      log "$name: pvbatch on $1 ranks failed (exit $2, ${why:-no signal}; in: ${where:-?}; ${mem:-}), log $pv/pvbatch_np$1.log"
      row "$name $cells paraview failed $1 - - - - $(load)"
    }
    if pv_run "$NP"; then pv_row "$NP"
    else
      pv_failed "$NP" "$?"
      if [ -n "$PV_FALLBACK_NP" ] && [ "$PV_FALLBACK_NP" != "$NP" ]; then
        if pv_run "$PV_FALLBACK_NP"; then pv_row "$PV_FALLBACK_NP"; else pv_failed "$PV_FALLBACK_NP" "$?"; fi
      fi
    fi
  fi

  # pbvr: one serve session, REPEAT frames per L (same camera), the median of each L's frames after its first counted.
  req="$OUT/${name}_serve.jsonl"; answers="$OUT/${name}_serve_answers.jsonl"
  /usr/bin/python3 - "$LS" "$REPEAT" "$OUT/${name}_pbvr" "$TARGET_E" "$OPACITY" > "$req" <<'PY'
import json, sys
ls, repeat, prefix, target, opacity = sys.argv[1].split(), int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
given = {"opacity": opacity} if opacity else {}
print(json.dumps({"output": f"{prefix}_warm.exr", "render": {"passes": 16, **given}}))
for L in ls:
    for r in range(repeat):
        print(json.dumps({"output": f"{prefix}_L{L}.exr", "render": {"passes": int(L), **given}}))
if target:
    for tiles in (0, 32):
        for r in range(repeat):
            print(json.dumps({"output": f"{prefix}_target{'_tiles' if tiles else ''}.exr",
                              "render": {"passes": 16384, "target_error": float(target), "converged_tiles": tiles,
                                         **given}}))
PY
  if ! capped /usr/bin/time -f "serve wall %e s, max RSS %M KB" timeout -k 10 "$SERVE_TIMEOUT" mpirun --bind-to none -np "$NP" "$PBVR" serve "$scene" < "$req" > "$answers" 2> "$OUT/${name}_serve.log"; then
    log "$name: pbvr serve failed: $(grep -v '^serve wall' "$OUT/${name}_serve.log" | tail -2 | tr '\n' ' ') ($(tail -1 "$OUT/${name}_serve.log"))"
  fi
  /usr/bin/python3 - "$answers" "$REPEAT" "$TARGET_E" > "$OUT/${name}_serve_rows.txt" <<'PY' || true
import json, sys
answers = [json.loads(l) for l in open(sys.argv[1])][2:]  # the ready line and the warm-up frame
repeat = int(sys.argv[2])
# Per L, the median of the frames after its first (ParaView's steady frame is the median of its
# frames after a warm-up): the upper median, as pv_frame.py takes it. Same seed and camera: the
# frames' images are identical, so the last one's file serves for E.
for k in range(0, len(answers) - repeat + 1, repeat):
    group = [a for a in answers[k + (1 if repeat > 1 else 0):k + repeat] if "frame_seconds" in a]
    if not group:
        continue
    a, times = group[-1], sorted(g["frame_seconds"] for g in group)
    mode = "serve" if not a.get("target_error") else ("target-tiles" if a.get("tiles") else "target")
    print(a["output"], mode, a["passes"], times[len(times) // 2], a.get("estimated_error", ""))
PY
  while read -r img mode passes sec est; do
    row "$name $cells pbvr $mode $NP $passes $sec - $(E_of "$img" "$ref") $(load)"
    [ "$mode" = serve ] || echo "$name: $mode: estimated E $est" >> "$OUT/target-estimates.txt"
  done < "$OUT/${name}_serve_rows.txt"

  # pbvr one-shot render: read + frame (wall time of the command) and frame_seconds.
  t0=$(date +%s.%N)
  if capped mpirun --bind-to none -np "$NP" "$PBVR" render "$scene" -o "$OUT/${name}_oneshot.exr" --passes "$ONESHOT_L" ${OPACITY:+--opacity "$OPACITY"} \
      --timings "$OUT/${name}_oneshot.json" > "$OUT/${name}_oneshot.log" 2>&1; then
    wall=$(echo "$(date +%s.%N) - $t0" | bc)
    fs=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["frame_seconds"])' "$OUT/${name}_oneshot.json")
    row "$name $cells pbvr render $NP $ONESHOT_L $fs $wall $(E_of "$OUT/${name}_oneshot.exr" "$ref") $(load)"
  else
    log "$name: pbvr render failed: $(tail -1 "$OUT/${name}_oneshot.log")"
  fi
done
/usr/bin/python3 scripts/paraview/vs_table.py "$csv" "$OUT/vs-paraview.md" "$OUT/vs-paraview.png"
echo "wrote $csv, $OUT/vs-paraview.md, $OUT/vs-paraview.png"
