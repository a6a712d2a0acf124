#!/usr/bin/env bash
# Installs what pbvr needs (apt), builds it in build/ and renders the built-in demo to demo.png
# with 2 MPI ranks (each rank owns half the demo mesh; min-z compositing merges them).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
source scripts/mpi-env.sh 2
mpirun --bind-to none --oversubscribe -np 2 build/pbvr demo -o demo.png
echo "demo: wrote $PWD/demo.png"
