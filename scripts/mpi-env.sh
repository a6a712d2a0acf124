# Sourced by the scripts: Open MPI as root, oversubscription, and PoCL threads per rank
# (cores / ranks, at least 1; a caller's POCL_MAX_PTHREAD_COUNT wins). Usage: source mpi-env.sh RANKS
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# Ranks waiting in a collective yield the core to PoCL threads instead of spinning.
export OMPI_MCA_mpi_yield_when_idle=1
command -v ssh >/dev/null 2>&1 || export OMPI_MCA_plm_rsh_agent=
_pbvr_ranks=${1:-1}
_pbvr_threads=$(( $(nproc) / _pbvr_ranks ))
export POCL_MAX_PTHREAD_COUNT="${POCL_MAX_PTHREAD_COUNT:-$(( _pbvr_threads > 0 ? _pbvr_threads : 1 ))}"
