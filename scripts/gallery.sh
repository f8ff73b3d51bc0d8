#!/usr/bin/env bash
# Renders the README gallery: the default scene from one viewpoint in plain DVR and in every
# importance-compositing mode, into docs/images/. Usage: scripts/gallery.sh [BINARY] [SIZE]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
binary=${1:-"$here/build/cli/idvr"}
size=${2:-256}
mkdir -p "$here/docs/images"
for mode in dvr mimp-cylindrical mimp-conical aimc-image aimc-object vpimc; do
  "$binary" render "$here/examples/default.json" -o "$here/docs/images/default-$mode.png" \
    --mode "$mode" --width "$size" --height "$size" --stats
done
# One picture of all six (needs ImageMagick: apt-get install imagemagick).
if [ -x /usr/bin/convert ]; then
  cd "$here/docs/images"
  /usr/bin/convert \( default-dvr.png default-mimp-cylindrical.png default-mimp-conical.png +append \) \
    \( default-aimc-image.png default-aimc-object.png default-vpimc.png +append \) -append gallery.png
fi
