#!/usr/bin/env bash
# Installs the Debian 12 packages pbvr needs (idempotent: does nothing when all are present).
set -euo pipefail
PKGS=(cmake g++ make pkg-config libgtest-dev libbenchmark-dev
      libvtk9-dev python3-vtk9 libopenimageio-dev openimageio-tools
      pocl-opencl-icd ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers
      libopenmpi-dev openmpi-bin librandom123-dev libcli11-dev nlohmann-json3-dev
      python3-matplotlib libcpp-httplib-dev ffmpeg)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The browser test of the HTTP service's viewer (tests/browser): Debian's chromium, node and npm
# from apt only where node is missing, and puppeteer-core (never a browser download) in
# ${PBVR_NPM_DIR:-~/.cache/pbvr-npm}, outside the source tree.
if ! command -v node >/dev/null 2>&1; then
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends nodejs npm
fi
if ! dpkg-query -W -f='${Status}' chromium 2>/dev/null | grep -q "install ok installed"; then
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends chromium
fi
NPM_DIR="${PBVR_NPM_DIR:-$HOME/.cache/pbvr-npm}"
if [ ! -d "$NPM_DIR/node_modules/puppeteer-core" ]; then
  mkdir -p "$NPM_DIR"
  # Without npm's registry the browser test skips (ctest Service.ViewerInChromium); the rest stands.
  PUPPETEER_SKIP_DOWNLOAD=1 npm install --no-audit --no-fund --prefix "$NPM_DIR" puppeteer-core@22 ||
    echo "setup: npm could not install puppeteer-core: the browser test will be skipped" >&2
fi
