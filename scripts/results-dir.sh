# Sourced by the benchmark scripts, before they change directory: where their results go, never
# into the source tree. Usage:
#   source scripts/results-dir.sh NAME "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
# RESULTS (an absolute path, created) is the DIR of `--out DIR` or `--out=DIR` (any place before a
# `--`), else $PBVR_RESULTS/NAME, else build/results/NAME in the repository. A relative DIR or
# $PBVR_RESULTS is taken from the caller's directory. pbvr_args: the arguments without --out.
_pbvr_name=$1
shift
_pbvr_out=""
pbvr_args=()
while [ $# -gt 0 ]; do
  case $1 in
    --) pbvr_args+=("$@"); break ;;
    --out) [ $# -ge 2 ] || { echo "--out needs a directory" >&2; exit 2; }; _pbvr_out=$2; shift 2 ;;
    --out=*) _pbvr_out=${1#--out=}; shift ;;
    *) pbvr_args+=("$1"); shift ;;
  esac
done
if [ -z "$_pbvr_out" ]; then
  if [ -n "${PBVR_RESULTS:-}" ]; then
    _pbvr_out=$PBVR_RESULTS/$_pbvr_name
  else
    _pbvr_out=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/build/results/$_pbvr_name
  fi
fi
mkdir -p "$_pbvr_out"
RESULTS=$(cd "$_pbvr_out" && pwd)
unset _pbvr_name _pbvr_out
