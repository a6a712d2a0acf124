#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang-15 -fsanitize=fuzzer,address,undefined) against
# build/libpbvr.so and runs each for SECONDS, growing a corpus seeded from fuzz/corpus/. Reports
# executions, corpus size and crashes per target; a crash's input is kept in OUT/<target>/crashes/.
#   scripts/fuzz.sh [--seconds S] [--target scene|mesh|all] [--out DIR]
# Defaults: 300 s per target (the long run), all targets, OUT = build/results/fuzz/. Exit 77 (a
# skip for ctest) when clang-15 or libFuzzer (libfuzzer-15-dev) is absent, 1 on a crash.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
seconds=300 target=all out=build/results/fuzz
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --target) target=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "fuzz.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
command -v clang++-15 > /dev/null || { echo "fuzz.sh: skipped: clang++-15 is not installed"; exit 77; }
probe=$(mktemp -d)
echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }' > "$probe/p.cpp"
if ! clang++-15 -fsanitize=fuzzer "$probe/p.cpp" -o "$probe/p" 2> /dev/null; then
  rm -rf "$probe"; echo "fuzz.sh: skipped: libFuzzer (libfuzzer-15-dev) is not installed"; exit 77
fi
rm -rf "$probe"
[ -f build/libpbvr.so ] || { echo "fuzz.sh: build/libpbvr.so is missing: build the pbvr_library target first" >&2; exit 2; }
cmake -S fuzz -B build/fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang-15 -DCMAKE_CXX_COMPILER=clang++-15 \
  -DPBVR_BUILD_DIR="$PWD/build" > build/fuzz-configure.log 2>&1 || { cat build/fuzz-configure.log; exit 2; }
nice -n 10 cmake --build build/fuzz -j2 > build/fuzz-build.log 2>&1 || { tail -40 build/fuzz-build.log; exit 2; }
[ "$target" = all ] && targets="scene mesh" || targets=$target
status=0
mkdir -p "$out"
table="$out/fuzz-table.md"
printf '| target | seconds | executions | corpus files | crashes |\n|---|---|---|---|---|\n' > "$table"
for t in $targets; do
  dir="$out/$t"
  mkdir -p "$dir/corpus" "$dir/crashes"
  cp -n fuzz/corpus/"$t"/* "$dir/corpus/" 2> /dev/null
  nice -n 10 build/fuzz/fuzz_"$t" "$dir/corpus" -max_total_time="$seconds" -print_final_stats=1 -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="$dir/crashes/" > "$dir/log.txt" 2>&1
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$dir/log.txt" | grep -o '[0-9]*$' | tail -1)
  crashes=$(find "$dir/crashes" -type f | wc -l)
  files=$(find "$dir/corpus" -type f | wc -l)
  echo "fuzz_$t: ${seconds} s, ${execs:-?} executions, corpus $files files, $crashes crashes"
  printf '| fuzz_%s | %s | %s | %s | %s |\n' "$t" "$seconds" "${execs:-?}" "$files" "$crashes" >> "$table"
  if [ "$crashes" -gt 0 ] || [ -z "$execs" ]; then
    status=1
    grep -m5 -E 'ERROR|SUMMARY|deadly' "$dir/log.txt"
  fi
done
cat "$table"
exit $status
