#!/usr/bin/env bash
# Installs every Debian 12 package that weft's build, tests and tools use.
# Idempotent: packages already present are skipped; apt-get runs only when something is missing.
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config ccache git
  libeigen3-dev libsuitesparse-dev libopenblas0-pthread
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  libnlopt-dev libnlopt-cxx-dev
  libtbb-dev nlohmann-json3-dev libcli11-dev catch2
  libcairo2-dev
  libosmesa6-dev libgl-dev libglfw3-dev libimgui-dev python3-glad
  poppler-utils xvfb xauth
)

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "weft: installing missing Debian packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
