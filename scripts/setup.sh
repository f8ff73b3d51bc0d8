#!/usr/bin/env bash
# Installs what idvr needs on Debian 12 (idempotent: does nothing when everything is present).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libembree-dev libglm-dev libopenimageio-dev libtbb-dev libhwy-dev
  libinsighttoolkit5-dev libgdcm-tools nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev libpng-dev libopenexr-dev
  mricron-data python3
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi
echo "setup: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
