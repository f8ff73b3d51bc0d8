#!/usr/bin/env bash
# Sanitizer stages: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (build-asan, RelWithDebInfo at -O1 -g1), then the fast backend's tests (labels differential and
# robustness) under ThreadSanitizer (build-tsan). Any sanitizer report fails the test that
# triggered it, and so this script.
#
#   ASAN_BUILD_DIR=build-asan  TSAN_BUILD_DIR=build-tsan
#   SANITIZERS="asan tsan"     the stages to run
#   ASAN_RUNNER=binary|ctest   binary (default): each GoogleTest executable runs once, all its
#                              tests in one process, then the cli ctest; ctest: one process per
#                              test as ctest discovers them (the same tests, but under ASan every
#                              process start costs seconds)
#   ASAN_CLI=1                 0: leave out the cli ctest (tests/cli/cli_tests.sh, ~6 min under
#                              ASan here) in the binary runner
#   ASAN_CTEST_ARGS=...        extra ctest arguments for ASAN_RUNNER=ctest (default: every test)
#   TSAN_LABELS=differential|robustness  the ctest labels (test areas) of the TSan stage
#   TSAN_EXCLUDE=REGEX         ctest -E for the TSan stage (ctest runner only; default: none),
#                              e.g. OnRealData: the real-data differential tests run the same
#                              threaded code as the synthetic ones, on bigger volumes (233 s of
#                              the 428 s TSan stage at 1059c20)
#   TSAN_RUNNER=ctest|binary   ctest (default): one process per test; binary: each executable
#                              once, all its tests in one process (differential here: 33 s, not
#                              125 s)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
asan_dir=${ASAN_BUILD_DIR:-"$here/build-asan"}
tsan_dir=${TSAN_BUILD_DIR:-"$here/build-tsan"}
stages=${SANITIZERS:-"asan tsan"}
asan_runner=${ASAN_RUNNER:-binary}
tsan_labels=${TSAN_LABELS:-"differential|robustness"}
tsan_tests=$(printf 'idvr_test_%s ' ${tsan_labels//|/ })
jobs=2

"$here/scripts/setup.sh"

# -g1: line tables and function names, all a sanitizer report and the LSan suppressions need;
# full -g made fast/kernels.cpp's compile 1.6x as long (219 s against 133 s), about 6% of the
# whole ASan build's compile CPU.
configure() {
  local dir=$1
  shift
  cmake -S "$here" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DIDVR_BUILD_BENCHMARKS=OFF "$@" >/dev/null
}

elapsed() { echo $(( $(date +%s) - $1 ))s; }

# Runs GoogleTest executables of build folder $1 (names $3...), $2 at a time, each once with all
# its tests in one process; a failing one prints its whole log and fails the stage. A name of the
# form NAME@K/N runs shard K of N of NAME's tests (GoogleTest's GTEST_SHARD_INDEX and
# GTEST_TOTAL_SHARDS), so that one long executable keeps both CPUs busy.
run_test_binaries() {
  local dir=$1 parallel=$2
  shift 2
  mkdir -p "$dir/logs"
  printf '%s\n' "$@" | xargs -P "$parallel" -I{} bash -c '
    job={}; name=${job%%@*}; log="$0/logs/${job//\//-of-}.log"
    shard=()
    if [ "$job" != "$name" ]; then
      part=${job#*@}
      shard=(env GTEST_SHARD_INDEX="${part%/*}" GTEST_TOTAL_SHARDS="${part#*/}")
    fi
    if (cd "$0/tests" && "${shard[@]}" "./$name" --gtest_brief=1 >"$log" 2>&1); then
      echo "sanitizers: $job ok"
    else
      cat "$log"; echo "sanitizers: $job FAILED"; exit 1
    fi' "$dir"
}

for stage in $stages; do
  start=$(date +%s)
  case $stage in
    asan)
      configure "$asan_dir" -DIDVR_SANITIZE=ON -DIDVR_TSAN=OFF
      cmake --build "$asan_dir" -j "$jobs"
      echo "sanitizers: asan build $(elapsed "$start")"
      # Leaks are errors too; UBSan stops at the first report (-fno-sanitize-recover).
      # Third-party leaks are suppressed by the library function that leaks (scripts/lsan.supp
      # says which and why; nothing of ours is). Its ITK entry needs a full unwind through teem,
      # which has no frame pointers.
      export LSAN_OPTIONS=suppressions="$here/scripts/lsan.supp"
      export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:fast_unwind_on_malloc=0
      export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
      test_start=$(date +%s)
      if [ "$asan_runner" = ctest ]; then
        ctest --test-dir "$asan_dir" --output-on-failure -j "$jobs" --timeout 900 \
          ${ASAN_CTEST_ARGS:-}
      else
        # The differential tests take 444 of the 620 CPU-seconds (December 17): in two shards,
        # started first, beside the rest.
        run_test_binaries "$asan_dir" "$jobs" idvr_test_differential@0/2 idvr_test_differential@1/2 \
          $(cd "$asan_dir/tests" && find . -maxdepth 1 -type f -executable -name 'idvr_test_*' \
            ! -name idvr_test_differential -printf '%f\n' | sort)
        if [ "${ASAN_CLI:-1}" != 0 ]; then
          ctest --test-dir "$asan_dir" --output-on-failure --timeout 900 -L cli
        fi
      fi
      echo "sanitizers: asan tests $(elapsed "$test_start"), stage $(elapsed "$start")"
      ;;
    tsan)
      configure "$tsan_dir" -DIDVR_TSAN=ON -DIDVR_SANITIZE=OFF
      # idvr-reference too: the robustness tests signal it while it renders on several threads.
      cmake --build "$tsan_dir" -j "$jobs" --target idvr-reference $tsan_tests
      echo "sanitizers: tsan build $(elapsed "$start")"
      test_start=$(date +%s)
      # The signal tests fork and exec idvr-reference from a process that ITK and TBB have made
      # multi-threaded; TSan then kills the child as soon as an at-fork handler starts a thread
      # ("starting new threads after multi-threaded fork"), before the exec that replaces it.
      # die_after_fork=0 lets the child reach its exec; idvr itself never forks.
      # TBB's scheduler is not built with TSan, so its internal synchronisation is invisible;
      # reports whose every frame is inside libtbb are suppressed. On SIGINT/SIGTERM the CLI's
      # handler calls _exit at once (docs/cli.md), possibly while a render thread started under
      # runRender is not yet joined; TSan calls that a thread leak, so thread leaks from there
      # are suppressed. Nothing else of ours is.
      supp=$(mktemp)
      trap 'rm -f "$supp"' EXIT
      # Embree (libembree3, not instrumented either) builds a proxy scene's BVH with TBB tasks of
      # its own: reports with a frame inside it are suppressed as well.
      printf 'race:libtbb.so\nthread:libtbb.so\nrace:libembree3.so\nthread:runRender\n' >"$supp"
      export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:die_after_fork=0:suppressions=$supp"
      if [ "${TSAN_RUNNER:-ctest}" = binary ]; then
        run_test_binaries "$tsan_dir" 1 $tsan_tests
      else
        ctest --test-dir "$tsan_dir" --output-on-failure -j "$jobs" --timeout 900 -L "$tsan_labels" \
          ${TSAN_EXCLUDE:+-E "$TSAN_EXCLUDE"}
      fi
      echo "sanitizers: tsan tests $(elapsed "$test_start"), stage $(elapsed "$start")"
      ;;
    *)
      echo "sanitizers: unknown stage '$stage' (asan, tsan)" >&2
      exit 2
      ;;
  esac
done
