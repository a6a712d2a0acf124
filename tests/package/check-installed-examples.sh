#!/usr/bin/env bash
# Installs pbvr from BUILD_DIR into a temporary prefix, builds SOURCE_DIR/examples as an unrelated
# CMake project with find_package(pbvr), runs both examples on 2 ranks at a tiny size, and checks
# that their frames exist and change over time (the field evolves), with `pbvr compare`.
#   check-installed-examples.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1 src=$2
work=$(mktemp -d /tmp/pbvr-package.XXXXXX)
# Open MPI's session directory, of this test's own: processes of concurrent tests sharing
# /tmp/ompi.HOST.UID race on creating and removing it.
export OMPI_MCA_orte_tmpdir_base="$work"
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
for f in include/pbvr/pbvr.hpp include/pbvr/pbvr.h lib/cmake/pbvr/pbvrConfig.cmake bin/pbvr; do
  [ -e "$work/prefix/$f" ] || { echo "FAIL: the install lacks $f"; exit 1; }
done
if ls "$work/prefix/include/pbvr" | grep -qv -E '^(pbvr\.hpp|pbvr\.h|Settings\.hpp|Image\.hpp|Error\.hpp)$'; then
  echo "FAIL: internal headers installed: $(ls "$work/prefix/include/pbvr")"; exit 1
fi
# The library, not the build tree: configure with nothing but the prefix.
cmake -S "$src/examples" -B "$work/examples" -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/examples" -j2 >/dev/null
libs=$(ldd "$work/examples/insitu_heat")  # (not piped into grep -q: pipefail would see ldd's SIGPIPE)
case $libs in
  *"$work/prefix/lib"*"/libpbvr.so"*) ;;
  *) echo "FAIL: insitu_heat does not link the installed libpbvr"; echo "$libs"; exit 1 ;;
esac
run() { timeout -k 10 240 mpirun -n 2 --bind-to none --oversubscribe "$@"; }
mkdir -p "$work/cpp" "$work/c"
run "$work/examples/insitu_heat" --size 10 --steps 40 --every 20 --passes 8 --image 64 --out "$work/cpp"
run "$work/examples/insitu_heat_c" 8 40 20 "$work/c"
pbvr="$work/prefix/bin/pbvr"
for d in cpp c; do
  for s in 00000 00020 00040; do [ -s "$work/$d/frame_$s.png" ] || { echo "FAIL: $d example wrote no frame_$s.png"; exit 1; }; done
  # The field evolves: the first and last frames differ by more than noise (E, eq. 17, 0-255).
  e=$("$pbvr" compare "$work/$d/frame_00000.png" "$work/$d/frame_00040.png" | awk '{print $2}')
  /usr/bin/python3 -c "import sys; e=float('$e'); print('$d example: E(first, last frame) =', e); sys.exit(0 if e > 1.0 else 1)" ||
    { echo "FAIL: the $d example's frames do not change over time"; exit 1; }
done
# Fortran, where a compiler is there: the installed module source with the example, -lpbvr.
if command -v mpifort >/dev/null 2>&1; then
  lib=$(dirname "$(find "$work/prefix" -name 'libpbvr.so' | head -n 1)")
  mkdir -p "$work/fortran"
  (cd "$work/fortran" && mpifort -O1 "$work/prefix/share/pbvr/fortran/pbvr.f90" \
     "$work/prefix/share/pbvr/fortran/insitu_fortran.f90" -L"$lib" -lpbvr -Wl,-rpath,"$lib" -o insitu_fortran)
  run "$work/fortran/insitu_fortran" "$work/fortran" >/dev/null
  for s in 00000 00010 00020; do [ -s "$work/fortran/frame_$s.png" ] || { echo "FAIL: the Fortran example wrote no frame_$s.png"; exit 1; }; done
  echo "Fortran example: 3 frames"
fi
echo "PASS: installed package builds and runs the examples"
