#!/usr/bin/env bash
# Compiles and caches the OpenCL kernel for P ranks (the built-in demo at 64x64, 2 passes, with the
# PoCL threads per rank mpi-env.sh gives), so that a benchmark's first measured frame is not the
# machine's first compile. The program depends on the threads per rank (one thread: no atomics), so
# each rank count has its own cache entry. Prints the seconds it took: several seconds the first time
# on a machine (PoCL builds the program, then the work-group function), a fraction of one afterwards.
#
#   scripts/warm-kernels.sh [P]   (default 1; env PBVR: the binary, default build/pbvr)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
np=${1:-1}
pbvr=${PBVR:-$root/build/pbvr}
source "$root/scripts/mpi-env.sh" "$np"
img=$(mktemp --suffix=.png); log=$(mktemp)
trap 'rm -f "$img" "$log"' EXIT
start=$(date +%s%N)
mpirun --bind-to none -np "$np" "$pbvr" demo -o "$img" --size 64x64 --passes 2 >"$log" 2>&1 ||
  { cat "$log" >&2; exit 1; }
ms=$(( ($(date +%s%N) - start) / 1000000 ))
printf 'warm-kernels: %d rank(s), %d PoCL thread(s) each: %d.%03d s (several seconds only on the first run)\n' \
  "$np" "$POCL_MAX_PTHREAD_COUNT" $((ms / 1000)) $((ms % 1000))
