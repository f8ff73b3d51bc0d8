#!/usr/bin/env bash
# Sanitizer stages: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (build-asan, RelWithDebInfo at -O1), then the fast backend's tests (labels differential and
# robustness) under ThreadSanitizer (build-tsan). Any sanitizer report fails the test that
# triggered it, and so this script.
#
#   ASAN_BUILD_DIR=build-asan  TSAN_BUILD_DIR=build-tsan
#   SANITIZERS="asan tsan"     the stages to run
#   ASAN_CTEST_ARGS=...        extra ctest arguments for the ASan stage (default: none, every test)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
asan_dir=${ASAN_BUILD_DIR:-"$here/build-asan"}
tsan_dir=${TSAN_BUILD_DIR:-"$here/build-tsan"}
stages=${SANITIZERS:-"asan tsan"}
jobs=2

"$here/scripts/setup.sh"

configure() {
  local dir=$1
  shift
  cmake -S "$here" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DIDVR_BUILD_BENCHMARKS=OFF "$@" >/dev/null
}

elapsed() { echo $(( $(date +%s) - $1 ))s; }

for stage in $stages; do
  start=$(date +%s)
  case $stage in
    asan)
      configure "$asan_dir" -DIDVR_SANITIZE=ON -DIDVR_TSAN=OFF
      cmake --build "$asan_dir" -j "$jobs"
      echo "sanitizers: asan build $(elapsed "$start")"
      # Leaks are errors too; UBSan stops at the first report (-fno-sanitize-recover).
      # OpenImageIO 2.4 leaks the error text of an ImageInput that fails to open (inside
      # libOpenImageIO's ImageInput::geterror); suppressed by name, nothing of ours is.
      printf 'leak:OpenImageIO_v2_4::ImageInput::geterror\n' >"$asan_dir/lsan.supp"
      LSAN_OPTIONS=suppressions="$asan_dir/lsan.supp" \
      ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
      UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        ctest --test-dir "$asan_dir" --output-on-failure -j "$jobs" --timeout 900 \
          ${ASAN_CTEST_ARGS:-}
      echo "sanitizers: asan done $(elapsed "$start")"
      ;;
    tsan)
      configure "$tsan_dir" -DIDVR_TSAN=ON -DIDVR_SANITIZE=OFF
      cmake --build "$tsan_dir" -j "$jobs" --target idvr_test_differential idvr_test_robustness
      echo "sanitizers: tsan build $(elapsed "$start")"
      # TBB's scheduler is not built with TSan, so its internal synchronisation is invisible;
      # reports whose every frame is inside libtbb are suppressed, nothing of ours is.
      supp=$(mktemp)
      trap 'rm -f "$supp"' EXIT
      printf 'race:libtbb.so\nthread:libtbb.so\n' >"$supp"
      TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp" \
        ctest --test-dir "$tsan_dir" --output-on-failure -j 1 --timeout 900 \
          -L 'differential|robustness'
      echo "sanitizers: tsan done $(elapsed "$start")"
      ;;
    *)
      echo "sanitizers: unknown stage '$stage' (asan, tsan)" >&2
      exit 2
      ;;
  esac
done
