#!/usr/bin/env bash
# Installs, builds and runs the whole test suite.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
"$here/scripts/build.sh"
ctest --test-dir "${BUILD_DIR:-$here/build}" --output-on-failure -j "$(nproc)" "$@"
