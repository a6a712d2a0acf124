#!/usr/bin/env bash
# Throughput benchmark (issue 5): particles/s, cells/s, culled cells/s and frame seconds per stage
# for lox_post_tet at 512x512 (49, 100, 1024 passes; 1 and 2 ranks), then the Google Benchmark
# micro-benchmarks. Usage: scripts/bench-throughput.sh [SCENE]   (OUT=dir for the JSON files)
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:-scenes/lox_post_tet.json}
OUT=${OUT:-bench-throughput}
mkdir -p "$OUT"
[ -x build/pbvr ] && [ -x build/pbvr_bench ] || { bash scripts/setup.sh; cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null; cmake --build build -j"$(nproc)" >/dev/null; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_mpi_yield_when_idle=1
cores=$(nproc)
printf '%-6s %-6s %10s %10s %10s %12s %12s %10s %10s\n' ranks passes frame_s gen_s comp_s Mparticles/s Mcells/s culled read_s
for np in 1 2; do
  for passes in 49 100 1024; do
    t="$OUT/np${np}_p${passes}.json"
    POCL_MAX_PTHREAD_COUNT=$(( cores / np > 0 ? cores / np : 1 )) \
      mpirun --bind-to none -np "$np" build/pbvr render "$SCENE" -o "$OUT/np${np}_p${passes}.png" \
      --passes "$passes" --timings "$t" 2>/dev/null
    /usr/bin/python3 - "$t" "$np" "$passes" <<'PY'
import json, sys
t = json.load(open(sys.argv[1])); s = t["stages_seconds"]
mx = lambda k: s[k]["max"] if k in s else 0.0
frame = sum(mx(k) for k in ("setup", "generate+project", "composite+average", "gather", "write"))
gen = mx("generate+project")
print(f'{sys.argv[2]:<6} {sys.argv[3]:<6} {frame:10.3f} {gen:10.3f} {mx("composite+average"):10.3f} '
      f'{t["particles"] / gen / 1e6 if gen else 0:12.2f} {t["cells"] * t["passes"] / gen / 1e6 if gen else 0:12.2f} '
      f'{t["cells_culled_transfer_function"]:10d} {mx("read"):10.3f}')
PY
  done
done
echo "frame_s excludes the file read; Mcells/s counts cell visits (cells x passes) per second of generate+project;"
echo "culled cells/s: BM_TransferFunctionCulling below (the range check; threads=1 for per core: POCL_MAX_PTHREAD_COUNT=1)."
POCL_MAX_PTHREAD_COUNT=$cores build/pbvr_bench --benchmark_min_time=0.5
