#!/usr/bin/env bash
# Throughput benchmark (issue 5): particles/s, cells/s, culled cells/s and frame seconds per stage
# for lox_post_tet at 512x512 (49, 100, 1024 passes; 1 and 2 ranks), then the Google Benchmark
# micro-benchmarks. Usage: scripts/bench-throughput.sh [--out DIR] [SCENE]
# Results (JSON, images, request files) go to DIR, else $PBVR_RESULTS/bench-throughput, else
# build/results/bench-throughput (scripts/results-dir.sh). env: PASSES_LIST ("49 100 1024"),
# FRAMES (6, frames of the serve orbit), OPACITY (empty: the scene's render.opacity, "auto" by
# default; "passes" measures as docs/performance.md's tables were, before "auto": no per-view opacity stage)
set -euo pipefail
source "$(dirname "$0")/results-dir.sh" bench-throughput "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "$0")/.."
SCENE=${1:-scenes/lox_post_tet.json}
OUT=$RESULTS
PASSES_LIST=${PASSES_LIST:-"49 100 1024"}
[ -x build/pbvr ] && [ -x build/pbvr_bench ] || { bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" >/dev/null; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_mpi_yield_when_idle=1
cores=$(nproc)
# The first run on a machine compiles the kernel (seconds): not part of any frame below.
for np in 1 2; do bash scripts/warm-kernels.sh "$np"; done
printf '%-6s %-6s %10s %10s %10s %12s %10s %12s %10s %10s\n' ranks passes frame_s gen_s comp_s Mparticles/s per_core Mcells/s culled read_s
for np in 1 2; do
  for passes in $PASSES_LIST; do
    t="$OUT/np${np}_p${passes}.json"
    threads=$(( cores / np > 0 ? cores / np : 1 ))
    POCL_MAX_PTHREAD_COUNT=$threads \
      mpirun --bind-to none -np "$np" build/pbvr render "$SCENE" -o "$OUT/np${np}_p${passes}.png" \
      --passes "$passes" ${OPACITY:+--opacity "$OPACITY"} --timings "$t" 2>/dev/null
    /usr/bin/python3 - "$t" "$np" "$passes" $(( np * threads )) <<'PY'
import json, sys
t = json.load(open(sys.argv[1])); s = t["stages_seconds"]
mx = lambda k: s[k]["max"] if k in s else 0.0
frame = t["frame_seconds"]  # wall, end of read to written file, slowest rank
gen = mx("generate+project")
rate = t["particles"] / gen / 1e6 if gen else 0
print(f'{sys.argv[2]:<6} {sys.argv[3]:<6} {frame:10.3f} {gen:10.3f} {mx("composite+average"):10.3f} '
      f'{rate:12.2f} {rate / int(sys.argv[4]):10.2f} {t["cells"] * t["passes"] / gen / 1e6 if gen else 0:12.2f} '
      f'{t["cells_culled_transfer_function"]:10d} {mx("read"):10.3f}')
PY
  done
done
echo "frame_s: wall seconds from the end of the file read to the written image on the slowest rank (it includes"
echo "cell setup; the OpenCL runtime loads before MPI_Init and the rest of the OpenCL start-up overlaps the read,"
echo "with one core per rank slowing it). The stage columns are maxima over ranks and overlap (a rank waits for the slowest). per_core: Mparticles/s"
echo "over ranks x PoCL threads per rank (cores / ranks). Mcells/s counts"
echo "cell visits (cells x passes) per second of generate+project."
echo
# In situ / interactive: one `pbvr serve` session, FRAMES frames orbiting the scene camera by 10 degrees
# each (a new view per frame: plan, particles, composite, write); the median over frames 2.. is the
# steady frame time without read, start-up and per-mesh setup.
FRAMES=${FRAMES:-6}
printf '%-6s %-6s %14s %12s %12s %12s\n' ranks passes steady_frame_s gen_s comp_avg_s write_s
for np in 1 2; do
  for passes in $PASSES_LIST; do
    req="$OUT/orbit_p${passes}.jsonl"
    /usr/bin/python3 - "$SCENE" "$passes" "$FRAMES" "$OUT" "${OPACITY:-}" > "$req" <<'PY'
import json, math, sys
s = json.load(open(sys.argv[1])); passes, frames, out = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
cam, given = s.get("camera"), ({"opacity": sys.argv[5]} if sys.argv[5] else {})
for f in range(frames):
    r = {"output": f"{out}/orbit_{f}.png", "render": {"passes": passes, **given}}
    if cam:
        p, c, a = cam["position"], cam["focal_point"], math.radians(10 * f)
        dx, dy = p[0] - c[0], p[1] - c[1]
        r["camera"] = dict(cam, position=[c[0] + dx * math.cos(a) - dy * math.sin(a),
                                          c[1] + dx * math.sin(a) + dy * math.cos(a), p[2]])
    print(json.dumps(r))
PY
    POCL_MAX_PTHREAD_COUNT=$(( cores / np > 0 ? cores / np : 1 )) \
      mpirun --bind-to none -np "$np" build/pbvr serve "$SCENE" < "$req" > "$OUT/serve_np${np}_p${passes}.jsonl" 2>/dev/null
    /usr/bin/python3 - "$OUT/serve_np${np}_p${passes}.jsonl" "$np" "$passes" <<'PY'
import json, statistics, sys
frames = [json.loads(l) for l in open(sys.argv[1])][2:]  # skip the ready line and the first frame
med = lambda f: statistics.median(f(t) for t in frames)
st = lambda k: (lambda t: t["stages_seconds"][k]["max"])
print(f'{sys.argv[2]:<6} {sys.argv[3]:<6} {med(lambda t: t["frame_seconds"]):14.3f} {med(st("generate+project")):12.3f} '
      f'{med(st("composite+average")):12.3f} {med(st("write")):12.3f}')
PY
  done
done
echo
echo "culled cells/s: BM_TransferFunctionCulling below (the range check; threads=1 for per core: POCL_MAX_PTHREAD_COUNT=1)."
POCL_MAX_PTHREAD_COUNT=$cores build/pbvr_bench --benchmark_min_time=0.5
