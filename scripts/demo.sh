#!/usr/bin/env bash
# Installs what pbvr needs (apt), builds it in build/ and renders the built-in demo to demo.png.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
# PoCL: one worker thread per core for the single rank (keeps a caller's setting).
export POCL_MAX_PTHREAD_COUNT="${POCL_MAX_PTHREAD_COUNT:-$(nproc)}"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
build/pbvr demo -o demo.png
echo "demo: wrote $PWD/demo.png"
