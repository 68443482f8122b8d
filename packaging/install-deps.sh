#!/usr/bin/env bash
# Installs every Debian 12 package that weft's build, tests and tools use.
# Idempotent: packages already present are skipped; apt-get runs only when something is missing.
#   packaging/install-deps.sh          what the build, tests, sanitizer build and tools need
#   packaging/install-deps.sh fuzz     also clang and its libFuzzer runtime (./weft.sh fuzz)
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config ccache git
  libeigen3-dev libsuitesparse-dev libopenblas0-pthread
  libcgal-dev libgmp-dev libmpfr-dev libboost-dev
  libnlopt-dev libnlopt-cxx-dev
  libtbb-dev nlohmann-json3-dev libcli11-dev catch2
  libspectra-dev
  libcairo2-dev libdxflib-dev hershey-fonts-data python3-ezdxf
  libosmesa6-dev libgl-dev libglfw3-dev libimgui-dev python3-glad
  poppler-utils xvfb xauth
)
# ASan/UBSan runtimes for ./weft.sh sanitize come with GCC (libasan8, libubsan1 via build-essential).
for group in "$@"; do
  case "$group" in
    fuzz) PKGS+=(clang libclang-rt-14-dev) ;;  # libclang_rt.fuzzer-x86_64.a is in libclang-rt-14-dev
    *) echo "install-deps.sh: unknown group '$group' (known: fuzz)" >&2; exit 2 ;;
  esac
done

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
