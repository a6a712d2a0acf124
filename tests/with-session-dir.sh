#!/usr/bin/env bash
# Runs the command with an Open MPI session directory of its own, removed after it: processes of
# concurrent tests (ctest -j) sharing /tmp/ompi.HOST.UID race on creating and removing it.
#   with-session-dir.sh COMMAND [ARG ...]
d=$(mktemp -d /tmp/pbvr-ompi-XXXXXX) || exit 1
OMPI_MCA_orte_tmpdir_base=$d "$@"
rc=$?
rm -rf "$d"
exit $rc
