#!/usr/bin/env bash
# Runs the benchmark suite (bench/) and the VTK peer, then writes docs/performance.md and the
# plots docs/images/perf-*.png from that one run.
#
#   scripts/bench-report.sh            # full suite, 3 repetitions, medians
#   BENCH_REPS=5 scripts/bench-report.sh
#   BENCH_SKIP_RUN=1 scripts/bench-report.sh   # rewrite the report from the last results
#
# Environment: BUILD (build folder, default build-bench), BENCH_REPS (repetitions of the core
# runs, default 3), BENCH_SWEEP_REPS (of the sweeps, default 1), BENCH_DENSE_REPS (of the dense
# frames and the roofline beside them, default 5), BENCH_REF_REPS (of the run
# that interleaves the reference with the fast backend, default 3), BENCH_REF256=1 (also the
# reference at 256^2),
# BENCH_MIN_TIME (seconds per repetition of a core run, default 0.01: one frame), BENCH_LARGE=0
# (skip the 512^3 phantom), VTK_FRAMES (frames per peer round, default 5), VTK_ROUNDS (rounds of
# the peer alternating with the fast backend's DVR frames, default 3), BENCH_THREAD_REPS (of the
# rounds of pinned 1-thread and 2-thread frames, default 5), BENCH_PAIR_ROUNDS (rounds
# of the pinned CPU 0 / CPU 1 / both runs, default 3), BENCH_PAIR_REPS (frames per pinned run,
# default 5), IDVR_DATA (data folder, default ../shared/data), BENCH_QUIET_WAIT (seconds to wait
# at most, after the build, for a quiet machine; default 300), BENCH_LOADED=1 or 0 (label the
# report as measured on a loaded machine or not; default: decided from the CPU time that other
# processes took during the run).
# Needs: cmake, ninja, python3, taskset (util-linux) for the pinned runs; for the peer
# python3-vtk9 and xvfb; for plots gnuplot-nox (apt-get install -y python3-vtk9 xvfb
# gnuplot-nox). The peer runs under /usr/bin/python3, where Debian installs the vtk module.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build-bench}"
REPS="${BENCH_REPS:-3}"
SWEEP_REPS="${BENCH_SWEEP_REPS:-1}"
MIN_TIME="${BENCH_MIN_TIME:-0.01}"
LARGE="${BENCH_LARGE:-1}"
VTK_FRAMES="${VTK_FRAMES:-5}"
export IDVR_DATA="${IDVR_DATA:-$ROOT/../shared/data}"
OUT="$BUILD/bench-results"
BENCH="$BUILD/bench/idvr_bench"

if [[ "${BENCH_SKIP_RUN:-0}" != 1 ]]; then
  # A new build folder gets no tests (the report does not need them); an existing one keeps its
  # own IDVR_BUILD_TESTS, so that a later ctest there does not run test binaries left over from
  # an older build while ctest still lists them.
  tests_flag=()
  [[ -f "$BUILD/CMakeCache.txt" ]] || tests_flag=(-DIDVR_BUILD_TESTS=OFF)
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DIDVR_BUILD_BENCHMARKS=ON \
    "${tests_flag[@]}" >/dev/null
  ninja -C "$BUILD" -j2 idvr_bench idvr
  rm -rf "$OUT.part" && mkdir -p "$OUT.part"
  # The build just ran on both cores, and other jobs may still: wait (at most BENCH_QUIET_WAIT
  # seconds, default 300) until the CPUs are busy less than a tenth of 5 s, so that the run
  # starts on a quiet machine. /proc/stat's cpu line: user nice system idle iowait irq softirq
  # steal.
  quiet_limit="${BENCH_QUIET_WAIT:-300}"
  waited=0
  while :; do
    read -r -a before </proc/stat
    sleep 5
    read -r -a after </proc/stat
    busy=$(((after[1] + after[2] + after[3] + after[6] + after[7]) -
      (before[1] + before[2] + before[3] + before[6] + before[7])))
    total=$((busy + (after[4] + after[5] + after[8]) - (before[4] + before[5] + before[8])))
    waited=$((waited + 5))
    ((busy * 10 < total || waited >= quiet_limit)) && break
  done
  echo "$waited $busy $total" >"$OUT.part/quiet-wait"
  echo "== waited ${waited} s for a quiet machine (busy $busy of $total ticks in the last 5 s)" >&2
  cat /proc/loadavg >"$OUT.part/loadavg-start"
  head -1 /proc/stat >"$OUT.part/cpustat-start"
  getconf CLK_TCK >"$OUT.part/clk-tck"
  times >"$OUT.part/children-cpu-start"
  lscpu >"$OUT.part/lscpu.txt"
  run() {  # name filter reps extra-args...
    local name="$1" filter="$2" reps="$3"
    shift 3
    echo "== $name ($filter)" >&2
    "$BENCH" --benchmark_filter="$filter" --benchmark_repetitions="$reps" \
      --benchmark_out="$OUT.part/$name.json" --benchmark_out_format=json "$@" >&2
  }
  # Core runs (backends, modes, threads, the dense case) get BENCH_REPS repetitions; the sweeps
  # (views, image sizes, schemes, phantom sizes) get BENCH_SWEEP_REPS, 1 by default, because a
  # fast frame takes seconds on a loaded machine. BENCH_SWEEP_MODES picks the modes of the view
  # sweep (all six: "[^/]*").
  real="scene:(engine|ct-head)/backend:fast"
  real_both="scene:(engine|ct-head)/backend:(reference|fast)"
  run roofline '^(roofline|gather)' "$REPS" --benchmark_min_time=0.5
  # Random interleaving spreads each benchmark's repetitions over the whole run, so a drift of
  # the machine's speed (30-45% within minutes on these VMs) lands on every mode and thread
  # count alike instead of on whichever ran during it: the ratios below come from these runs.
  # Their files keep every repetition (display_aggregates_only shows only the medians): the
  # report's 95% intervals of the target ratios resample them.
  run fast-core "$real/mode:[^/]*/scheme:scene/size:512/view:scene/threads:[12]/opt:default/" "$REPS" \
    --benchmark_min_time="$MIN_TIME" --benchmark_display_aggregates_only=true \
    --benchmark_enable_random_interleaving=true
  # 1 -> 2 threads at one moment (the bench's threads/ family): rounds of a 1-thread frame pinned
  # to CPU 0, one pinned to CPU 1 and a 2-thread frame, back to back, because the two vCPUs can
  # differ in speed for minutes and each one's speed moves within tens of seconds.
  # BENCH_THREAD_REPS repetitions of three rounds per case, in order.
  run thread-rounds '^threads/' "${BENCH_THREAD_REPS:-5}" --benchmark_display_aggregates_only=true
  # What the kernel costs: the same frames with every kernel call made twice (kernel-twice),
  # their repetitions interleaved with the default frames' in a run of their own, several frames
  # per repetition (one frame scatters by 10% on these VMs, and the share is a difference).
  run fast-kernel "$real/mode:[^/]*/scheme:scene/size:512/view:scene/threads:2/opt:(default|kernel-twice)/" \
    "${BENCH_KERNEL_REPS:-9}" --benchmark_min_time=0.3 --benchmark_display_aggregates_only=true \
    --benchmark_enable_random_interleaving=true
  # The dense case classifies every lattice point (tens of millions per frame): one thread, as
  # the roofline kernel, whose 64³ run shares the process, its repetitions interleaved at random
  # with the dense frames', so the fraction compares the two at one phase of the machine.
  run fast-dense "^roofline/volume:64/|$real/mode:dvr/scheme:scene/size:512/view:scene/threads:1/opt:dense/" \
    "${BENCH_DENSE_REPS:-5}" --benchmark_min_time=0.01 --benchmark_enable_random_interleaving=true
  # What a second thread can gain on this machine at all: the same 1-thread DVR frames pinned to
  # CPU 0 alone, to CPU 1 alone, and in two processes on CPUs 0 and 1 at once (no shared state, so
  # their combined rate is what perfect threading could reach); rounds alternate the three so a
  # drift of the machine's speed lands on each. These VMs' two CPUs do not always run at one speed.
  if command -v taskset >/dev/null && [[ "$(nproc)" -ge 2 ]]; then
    pair="$real/mode:dvr/scheme:scene/size:512/view:scene/threads:1/opt:default/"
    pinned() {  # cpu file
      taskset -c "$1" "$BENCH" --benchmark_filter="$pair" --benchmark_repetitions="${BENCH_PAIR_REPS:-5}" \
        --benchmark_min_time="$MIN_TIME" --benchmark_out="$OUT.part/$2.json" \
        --benchmark_out_format=json >/dev/null 2>&1 || echo "pinned run $2 failed" >&2
    }
    echo "== cpu pair ($pair)" >&2
    for round in $(seq "${BENCH_PAIR_ROUNDS:-3}"); do
      pinned 0 "cpu-alone0-$round"
      pinned 1 "cpu-alone1-$round"
      pinned 0 "cpu-both0-$round" &
      pinned 1 "cpu-both1-$round"
      wait
    done
  fi
  # Peak memory: one process per scene, so that no other scene's volume is in the high-water
  # mark (ru_maxrss covers the whole process).
  for scene in engine ct-head; do
    run "memory-$scene" "scene:$scene/backend:fast/mode:(dvr|aimc-image|vpimc)/scheme:scene/size:512/view:scene/threads:2/opt:default/" 1 \
      --benchmark_min_time=0.01
  done
  # The peer in rounds that alternate with the fast backend's same DVR frames (VTK_ROUNDS,
  # VTK_FRAMES frames each), so both see the same drift of the machine's speed; the report's
  # ratios take the fast frames of these rounds.
  for scene in engine ct-head; do
    "$BENCH" --print-peer-setup="$scene" >"$OUT.part/peer-setup-$scene.json"
    if /usr/bin/python3 -c "import vtk" 2>/dev/null && command -v xvfb-run >/dev/null; then
      # idvr's DVR image of the same view, for the peer's check that the two images look alike.
      "$BUILD/cli/idvr" render "$ROOT/examples/$scene.json" --data "$IDVR_DATA" --mode dvr \
        --width 512 --height 512 -o "$OUT.part/idvr-$scene.png" >/dev/null ||
        echo "idvr render failed for $scene: no likeness check" >&2
      like=()
      [[ -f "$OUT.part/idvr-$scene.png" ]] &&
        like=(--like "$OUT.part/idvr-$scene.png" --side "$OUT.part/peer-side-$scene.png")
      for round in $(seq "${VTK_ROUNDS:-3}"); do
        echo "== vtk peer $scene, round $round" >&2
        xvfb-run -a /usr/bin/python3 "$ROOT/bench/peers/vtk_peer.py" --scene "$scene" \
          --setup "$OUT.part/peer-setup-$scene.json" --frames "$VTK_FRAMES" --threads 2 \
          --size 512 --out "$OUT.part/vtk-$scene.png" "${like[@]}" \
          >"$OUT.part/vtk-$scene-$round.json" ||
          echo "vtk peer failed for $scene" >&2
        "$BENCH" --benchmark_filter="scene:$scene/backend:fast/mode:dvr/scheme:scene/size:512/view:scene/threads:2/opt:default/" \
          --benchmark_repetitions="$VTK_FRAMES" --benchmark_min_time="$MIN_TIME" \
          --benchmark_out="$OUT.part/peer-fast-$scene-$round.json" --benchmark_out_format=json \
          >/dev/null 2>&1 || echo "fast frames beside the peer failed for $scene" >&2
      done
    else
      echo "python3-vtk9 or xvfb missing: no peer figures" >&2
    fi
  done
  # Fast against the reference: both backends in one run, their repetitions interleaved at
  # random, so the ratios do not depend on how fast the machine was while one of them ran.
  run reference "$real_both/mode:[^/]*/scheme:scene/size:512/view:scene/threads:2/opt:default/" \
    "${BENCH_REF_REPS:-3}" --benchmark_display_aggregates_only=true \
    --benchmark_enable_random_interleaving=true
  if [[ "${BENCH_REF256:-0}" == 1 ]]; then run reference-256 'backend:reference/.*/size:256/' 1; fi
  # Sweeps last: a run cut short still has the figures the targets need.
  run fast-views "$real/mode:${BENCH_SWEEP_MODES:-(dvr|aimc-image|vpimc)}/scheme:scene/size:512/view:[0-9]+/threads:2/" \
    "$SWEEP_REPS" --benchmark_min_time=0.01
  run fast-sizes "$real/mode:[^/]*/scheme:scene/size:(256|1024)/view:scene/threads:2/" \
    "$SWEEP_REPS" --benchmark_min_time=0.01
  run fast-schemes "$real/mode:[^/]*/scheme:(opacity|screen-door|thinning|style)/" \
    "$SWEEP_REPS" --benchmark_min_time=0.01
  phantoms="spheres-(64|128|256|512)"
  [[ "$LARGE" == 1 ]] || phantoms="spheres-(64|128|256)"
  run fast-phantoms "scene:$phantoms/backend:fast/" "$SWEEP_REPS" --benchmark_min_time=0.01
  # Where the fast backend's time goes: perf's flat profile of about a second of 1-thread frames
  # of each scene's DVR and its own mode (one set-up frame and the volume's loading included),
  # when perf is usable. A parallelFor body that the compiler inlined into TBB's start_for is
  # named by the function whose loop it is, before the names are cut to 140 characters (cut,
  # they read as TBB's own: until December 18 the set-up loops of StepCache counted as "TBB
  # scheduling").
  if [[ "${BENCH_PROFILE:-1}" == 1 ]] && command -v perf >/dev/null; then
    for spec in engine:dvr engine:aimc-image ct-head:dvr ct-head:vpimc; do
      scene="${spec%%:*}" mode="${spec#*:}"
      echo "== perf profile $scene $mode" >&2
      if perf record -F 499 -g -o "$OUT.part/perf.data" -- "$BENCH" \
        --benchmark_filter="scene:$scene/backend:fast/mode:$mode/scheme:scene/size:512/view:scene/threads:1/opt:default/" \
        --benchmark_min_time=1 >/dev/null 2>&1; then
        perf report -i "$OUT.part/perf.data" --no-children --stdio --sort symbol -g none 2>/dev/null |
          grep -E '^ +[0-9]' | sed -E 's/ +- +- +$//' |
          sed -E 's/tbb::detail::d1::dynamic_grainsize_mode.*(traceFootprints|FootprintTracer).*/TBB body of FootprintTracer::tracePass (footprint rays, inlined)/' |
          sed -E 's/tbb::detail::d1::start_for.*makeFieldData.*/TBB body of fast::makeFieldData (renderer set-up)/' |
          sed -E 's/tbb::detail::d1::start_for.*FastRenderer::render.*/TBB body of FastRenderer::render/' |
          sed -E 's/tbb::detail::d1::start_for<.*parallel_for_body_wrapper<idvr::parallelFor<((\(anonymous namespace\)|[^(<])*)\(.*/TBB body of \1 (inlined)/' |
          sed -E 's/_ZN3tbb6detail2d19start_for[^ ]*regionVoxels[^ ]*/TBB body of regionVoxels (inlined)/' |
          sed -E 's/_ZN3tbb6detail2d19start_for[^ ]*/TBB body (a name perf could not demangle)/' |
          sed -E 's/idvr::fast::\(anonymous namespace\)::FastRenderer::render\(idvr::FrameRequest const&\)::\{lambda\(\)#2\}::operator\(\)\(\) const::\{lambda\(int\)#1\}::operator\(\).*/render tile body (renderPixel: phases A and C, inlined)/' |
          cut -c1-140 >"$OUT.part/profile-$scene-$mode.all" || true
        head -15 "$OUT.part/profile-$scene-$mode.all" >"$OUT.part/profile-$scene-$mode.txt" || true
      fi
      rm -f "$OUT.part/perf.data"
    done
  fi
  cat /proc/loadavg >"$OUT.part/loadavg-end"
  head -1 /proc/stat >"$OUT.part/cpustat-end"
  # The CPU time of this script's finished children (every run above): with the machine's busy
  # time between the two cpustat files, what other jobs took meanwhile.
  times >"$OUT.part/children-cpu-end"
  rm -rf "$OUT" && mv "$OUT.part" "$OUT"
fi

# A run stopped part-way leaves its figures in $OUT.part; report from those if that is all.
[[ -d "$OUT" ]] || OUT="$OUT.part"
python3 "$ROOT/bench/report.py" --results "$OUT" --docs "$ROOT/docs" --readme "$ROOT/README.md"
