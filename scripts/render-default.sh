#!/usr/bin/env bash
# Installs, builds and renders the default scene (Colin27 head from Debian's mricron-data, the
# hippocampi and amygdalae in focus through the cortex) to out/default.png.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
"$here/scripts/setup.sh"
"$here/scripts/build.sh"
mkdir -p "$here/out"
"$here/build/cli/idvr" render "$here/examples/default.json" -o "$here/out/default.png" --stats
echo "wrote $here/out/default.png"
