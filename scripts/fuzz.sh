#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang-14 (ASan + UBSan) and runs each one for a
# bounded time from its seed corpus. Fails if any target finds a crash, a leak, a sanitizer report
# or a timeout. Crash inputs are left in $BUILD_DIR/artifacts/<target>/; copy them into
# tests/fuzz/regressions/<target>/ so that idvr_test_robustness replays them in every build.
#
#   FUZZ_SECONDS=45  time per target (libFuzzer -max_total_time)
#   FUZZ_TARGETS="scene raw ..."  a subset (default: all)
#   BUILD_DIR=build-fuzz
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-"$here/build-fuzz"}
seconds=${FUZZ_SECONDS:-45}
targets=${FUZZ_TARGETS:-"scene raw image_stack preset mesh nhdr render differential"}

build_start=$(date +%s)
"$here/scripts/setup.sh"
# The compiler and its fuzzer/sanitizer runtimes (idempotent, like setup.sh).
missing=()
for p in clang-14 libclang-rt-14-dev lld-14; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "fuzz: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Libraries get coverage instrumentation without the fuzzer's main; the targets add
# -fsanitize=fuzzer themselves (tests/fuzz/CMakeLists.txt).
sanitize="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
# -g1 (clang: line tables only; g++ for the ITK file takes it too): enough for the reports'
# stacks, and the build's compiles are much shorter than with full -g.
cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_C_FLAGS="-fsanitize=fuzzer-no-link $sanitize" \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link $sanitize" \
  -DCMAKE_EXE_LINKER_FLAGS="-fuse-ld=lld-14 -fsanitize=address,undefined" \
  -DCMAKE_MODULE_LINKER_FLAGS="-fuse-ld=lld-14 -fsanitize=address,undefined" \
  -DCMAKE_CXX_COMPILER_LAUNCHER="$here/tests/fuzz/itk_gcc_launcher.sh" \
  -DIDVR_FUZZ=ON -DIDVR_BUILD_BENCHMARKS=OFF -DIDVR_SIMD_BEST_TARGET_ONLY=ON >/dev/null
cmake --build "$build_dir" -j 2 --target $(for t in $targets; do printf 'idvr_fuzz_%s ' "$t"; done)
echo "fuzz: build $(( $(date +%s) - build_start ))s"
run_start=$(date +%s)

asan_options=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
# Third-party leaks, suppressed by the library function that leaks (scripts/lsan.supp says which
# and why; nothing of idvr's is suppressed).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$here/scripts/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
for t in $targets; do
  corpus="$build_dir/corpus/$t"      # grows while fuzzing; the seeds stay untouched
  artifacts="$build_dir/artifacts/$t/"
  mkdir -p "$corpus" "$artifacts"
  seeds=("$here/tests/fuzz/corpus/$t")
  [ -d "$here/tests/fuzz/regressions/$t" ] && seeds+=("$here/tests/fuzz/regressions/$t")
  # The teem suppression matches ITK's frame above teem's, which only a full unwind reaches
  # (teem has no frame pointers); it costs the nhdr target about 3x in executions per second.
  export ASAN_OPTIONS=$asan_options
  [ "$t" = nhdr ] && export ASAN_OPTIONS=$asan_options:fast_unwind_on_malloc=0
  echo "fuzz: $t for ${seconds}s"
  start=$(date +%s)
  if "$build_dir/tests/fuzz/idvr_fuzz_$t" "$corpus" "${seeds[@]}" \
       -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
       -artifact_prefix="$artifacts" -print_final_stats=1 >"$build_dir/fuzz-$t.log" 2>&1; then
    echo "fuzz: $t ok ($(( $(date +%s) - start ))s, $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$build_dir/fuzz-$t.log" | grep -o '[0-9]*$') runs)"
  else
    echo "fuzz: $t FAILED; log $build_dir/fuzz-$t.log, inputs in $artifacts"
    grep -m5 -E 'ERROR|SUMMARY|runtime error|Test unit written' "$build_dir/fuzz-$t.log" || true
    failed+=("$t")
  fi
done
echo "fuzz: runs $(( $(date +%s) - run_start ))s"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]}"
  exit 1
fi
echo "fuzz: all targets clean"
