#!/usr/bin/env bash
# Installs the Debian 12 packages pbvr needs (idempotent: does nothing when all are present).
set -euo pipefail
PKGS=(cmake g++ make pkg-config libgtest-dev libbenchmark-dev
      libvtk9-dev python3-vtk9 libopenimageio-dev openimageio-tools
      pocl-opencl-icd ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers
      libopenmpi-dev openmpi-bin librandom123-dev libcli11-dev nlohmann-json3-dev
      python3-matplotlib ffmpeg)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "setup: installing ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
