#!/usr/bin/env bash
# weft's two-command entry point for a fresh Debian 12 machine.
#   ./weft.sh demo [weft demo flags]   install what is missing, build (Release), run the demo
#   ./weft.sh test                     install what is missing, build (Release), run every test
#   ./weft.sh build                    install what is missing and build only
#   ./weft.sh run ARGS...              build, then run `weft ARGS...`
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
build="${WEFT_BUILD_DIR:-$here/build}"
jobs="${WEFT_JOBS:-$(nproc)}"

build_weft() {
  "$here/packaging/install-deps.sh"
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release ${WEFT_CMAKE_ARGS:-} >/dev/null
  cmake --build "$build" --parallel "$jobs"
}

cmd="${1:-demo}"
shift || true
case "$cmd" in
  demo)  build_weft; exec "$build/app/weft" demo "$@" ;;
  test)  build_weft; cd "$build"; exec ctest --output-on-failure --parallel "$jobs" "$@" ;;
  build) build_weft ;;
  run)   build_weft; exec "$build/app/weft" "$@" ;;
  *) echo "usage: ./weft.sh demo|test|build|run [args]" >&2; exit 2 ;;
esac
