#!/usr/bin/env bash
# Runs tests/browser/viewer_test.mjs where node, Debian's chromium and puppeteer-core (installed by
# scripts/setup.sh into NPM_DIR) are present; otherwise says which is missing and exits 77 (skipped).
# Usage: run-viewer-test.sh PBVR SOURCE_DIR NPM_DIR
set -u
PBVR=$1 SOURCE=$2 NPM_DIR=$3
command -v node >/dev/null || { echo "skipped: node is not installed (scripts/setup.sh installs it)"; exit 77; }
[ -x /usr/bin/chromium ] || { echo "skipped: /usr/bin/chromium is not installed (scripts/setup.sh installs it)"; exit 77; }
[ -d "$NPM_DIR/node_modules/puppeteer-core" ] ||
  { echo "skipped: puppeteer-core is not in $NPM_DIR/node_modules (scripts/setup.sh installs it)"; exit 77; }
# Open MPI's session directory, of this test's own: processes of concurrent tests sharing
# /tmp/ompi.HOST.UID race on creating and removing it.
OMPI_MCA_orte_tmpdir_base=$(mktemp -d /tmp/pbvr-ompi-XXXXXX) || exit 1
export OMPI_MCA_orte_tmpdir_base
trap 'rm -rf "$OMPI_MCA_orte_tmpdir_base"' EXIT
node "$SOURCE/tests/browser/viewer_test.mjs" "$PBVR" "$SOURCE" "$NPM_DIR/node_modules"
