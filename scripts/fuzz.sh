#!/usr/bin/env bash
# Fuzzes the readers: builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) in
# build-fuzz/ and runs each for a bounded time over a seed corpus made from data/.
#
#   scripts/fuzz.sh [SECONDS]     SECONDS per target, default 60
#
# Exit status: 0 when no target found anything; 1 when one crashed, hung (> 10 s on one input),
# leaked, broke a sanitizer check or allocated beyond 2 GB; the input that did it is kept in
# build-fuzz/crashes/ (replay: build-fuzz/tests/fuzz/fuzz_TARGET FILE). The working corpus
# grows in build-fuzz/corpus/ from run to run. CDPM_FUZZ_BUILD overrides the build directory.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
build="${CDPM_FUZZ_BUILD:-build-fuzz}"
targets=(fuzz_case fuzz_csv fuzz_measurements)

# Debian's clang and its libFuzzer runtime, installed when missing (as scripts/install_deps.sh).
missing=()
for p in clang libclang-rt-14-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "fuzz: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# Debian's SUNDIALS package asks for OpenMP; clang uses GCC's libgomp (no libomp needed).
gomp="$(g++ -print-file-name=libgomp.so)"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" \
      -DOpenMP_CXX_FLAGS=-fopenmp=libgomp -DOpenMP_CXX_LIB_NAMES=gomp -DOpenMP_gomp_LIBRARY="$gomp" \
      -DCDPM_FUZZ=ON -DCDPM_BUILD_TESTS=OFF -DCDPM_BUILD_APPS=OFF -DCDPM_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j 2 --target "${targets[@]}"

# Seeds: the bundled cases for the case reader, the bundled tables for the CSV readers (the
# first byte of a CSV seed selects the cables / case and table kind, see the targets).
seed() {  # seed TARGET PREFIX_BYTE FILE...
  local dir="$build/corpus/$1" prefix="$2"
  shift 2
  mkdir -p "$dir"
  for f in "$@"; do
    [ "$(stat -c %s "$f")" -le 65536 ] || continue
    local name
    name="$(echo "$f" | tr '/' '_')"
    if [ -z "$prefix" ]; then
      cp "$f" "$dir/$name"
    else
      { printf "$prefix"; cat "$f"; } > "$dir/${prefix//\\/}_$name"
    fi
  done
}
mapfile -t yamls < <(find data -name '*.yaml' | sort)
mapfile -t csvs < <(find data -name '*.csv' | sort)
seed fuzz_case "" "${yamls[@]}"
for b in '\001' '\003' '\005'; do seed fuzz_csv "$b" "${csvs[@]}"; done
for b in '\000' '\001' '\002' '\003'; do seed fuzz_measurements "$b" "${csvs[@]}"; done
# Inputs that once failed (tests/fuzz/regressions/TARGET/): every run replays them first.
for t in "${targets[@]}"; do
  [ -d "tests/fuzz/regressions/$t" ] && cp tests/fuzz/regressions/"$t"/* "$build/corpus/$t/"
done

mkdir -p "$build/crashes"
failed=()
for t in "${targets[@]}"; do
  echo "fuzz: $t for $seconds s"
  if ! ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
       "$build/tests/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -print_final_stats=1 -artifact_prefix="$build/crashes/$t-" "$build/corpus/$t" \
       < /dev/null > "$build/$t.log" 2>&1; then
    failed+=("$t")
    tail -n 60 "$build/$t.log"
  fi
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$build/$t.log" | sed "s/^/fuzz: $t: /" || true
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (inputs in $build/crashes/, logs in $build/*.log)"
  exit 1
fi
echo "fuzz: no findings in ${#targets[@]} targets x $seconds s"
