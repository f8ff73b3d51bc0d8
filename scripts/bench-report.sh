#!/usr/bin/env bash
# Runs the benchmark suite (bench/) and the VTK peer, then writes docs/performance.md and the
# plots docs/images/perf-*.png from that one run.
#
#   scripts/bench-report.sh            # full suite, 3 repetitions, medians
#   BENCH_REPS=5 scripts/bench-report.sh
#   BENCH_SKIP_RUN=1 scripts/bench-report.sh   # rewrite the report from the last results
#
# Environment: BUILD (build folder, default build-bench), BENCH_REPS (repetitions, default 3),
# BENCH_MIN_TIME (seconds per repetition of a fast run, default 0.3), BENCH_LARGE=0 (skip the
# 512^3 phantom), VTK_FRAMES (default 10), IDVR_DATA (data folder, default ../shared/data),
# BENCH_LOADED=1 (label the report as measured on a loaded machine; default: decided from the
# load average at the start). Needs: cmake, ninja, python3; for the peer python3-vtk9 and
# xvfb; for plots gnuplot-nox (apt-get install -y python3-vtk9 xvfb gnuplot-nox). The peer runs
# under /usr/bin/python3, where Debian installs the vtk module.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${BUILD:-$ROOT/build-bench}"
REPS="${BENCH_REPS:-3}"
MIN_TIME="${BENCH_MIN_TIME:-0.3}"
LARGE="${BENCH_LARGE:-1}"
VTK_FRAMES="${VTK_FRAMES:-10}"
export IDVR_DATA="${IDVR_DATA:-$ROOT/../shared/data}"
OUT="$BUILD/bench-results"
BENCH="$BUILD/bench/idvr_bench"

if [[ "${BENCH_SKIP_RUN:-0}" != 1 ]]; then
  cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DIDVR_BUILD_BENCHMARKS=ON \
    -DIDVR_BUILD_TESTS=OFF >/dev/null
  ninja -C "$BUILD" -j2 idvr_bench
  rm -rf "$OUT.part" && mkdir -p "$OUT.part"
  cat /proc/loadavg >"$OUT.part/loadavg-start"
  lscpu >"$OUT.part/lscpu.txt"
  run() {  # name filter reps extra-args...
    local name="$1" filter="$2" reps="$3"
    shift 3
    echo "== $name ($filter)" >&2
    "$BENCH" --benchmark_filter="$filter" --benchmark_repetitions="$reps" \
      --benchmark_out="$OUT.part/$name.json" --benchmark_out_format=json "$@" >&2
  }
  fast_filter="backend:fast"
  [[ "$LARGE" == 1 ]] || fast_filter="scene:(engine|ct-head|spheres-64|spheres-128|spheres-256)/backend:fast"
  run roofline '^roofline' "$REPS" --benchmark_min_time=0.5
  run fast "$fast_filter" "$REPS" --benchmark_min_time="$MIN_TIME" \
    --benchmark_report_aggregates_only=true
  run reference 'backend:reference/.*/size:512/' 1
  run reference-256 'backend:reference/.*/size:256/' 1
  # Peak memory: one process per scene, so that no other scene's volume is in the high-water
  # mark (ru_maxrss covers the whole process).
  for scene in engine ct-head spheres-256; do
    run "memory-$scene" "scene:$scene/backend:fast/mode:[^/]*/scheme:scene/size:512/view:scene/threads:2/opt:default\$" 1 \
      --benchmark_min_time=0.05
  done
  for scene in engine ct-head; do
    "$BENCH" --print-peer-setup="$scene" >"$OUT.part/peer-setup-$scene.json"
    if /usr/bin/python3 -c "import vtk" 2>/dev/null && command -v xvfb-run >/dev/null; then
      echo "== vtk peer $scene" >&2
      xvfb-run -a /usr/bin/python3 "$ROOT/bench/peers/vtk_peer.py" --scene "$scene" \
        --setup "$OUT.part/peer-setup-$scene.json" --frames "$VTK_FRAMES" --threads 2 \
        --size 512 --out "$OUT.part/vtk-$scene.png" >"$OUT.part/vtk-$scene.json" ||
        echo "vtk peer failed for $scene" >&2
    else
      echo "python3-vtk9 or xvfb missing: no peer figures" >&2
    fi
  done
  cat /proc/loadavg >"$OUT.part/loadavg-end"
  rm -rf "$OUT" && mv "$OUT.part" "$OUT"
fi

python3 "$ROOT/bench/report.py" --results "$OUT" --docs "$ROOT/docs"
