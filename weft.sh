#!/usr/bin/env bash
# weft's two-command entry point for a fresh Debian 12 machine.
#   ./weft.sh demo [weft demo flags]   install what is missing, build (Release), run the demo
#   ./weft.sh test                     install what is missing, build (Release), run every test
#   ./weft.sh build                    install what is missing and build only
#   ./weft.sh run ARGS...              build, then run `weft ARGS...`
#   ./weft.sh sanitize [ctest args]    ASan + UBSan build in build-asan, run the fast tests (not label slow)
#   ./weft.sh fuzz [SECONDS]           libFuzzer targets (clang) in build-fuzz, SECONDS (default 60) each
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
build="${WEFT_BUILD_DIR:-$here/build}"
jobs="${WEFT_JOBS:-$(nproc)}"

build_weft() {
  "$here/packaging/install-deps.sh"
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release ${WEFT_CMAKE_ARGS:-} >/dev/null
  cmake --build "$build" --parallel "$jobs"
}

sanitize() {
  "$here/packaging/install-deps.sh"
  local dir="${WEFT_ASAN_BUILD_DIR:-$here/build-asan}"
  # -O1 with assertions on (no NDEBUG): Eigen's bounds checks stay in; no GUI (ImGui/GLFW are not
  # what this build checks, and the headless GUI tests skip themselves without it).
  cmake -S "$here" -B "$dir" -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_FLAGS_SANITIZE="-O1 -g1" \
    -DCMAKE_C_FLAGS_SANITIZE="-O1 -g1" -DWEFT_SANITIZE=ON -DWEFT_BUILD_GUI=OFF >/dev/null
  cmake --build "$dir" --parallel "$jobs"
  cd "$dir"
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0"
  export LSAN_OPTIONS="suppressions=$here/tests/sanitize/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$here/tests/sanitize/ubsan.supp"
  exec ctest --output-on-failure --parallel "$jobs" -LE slow "$@"
}

fuzz() {
  local secs="${1:-60}"
  "$here/packaging/install-deps.sh" fuzz
  local dir="${WEFT_FUZZ_BUILD_DIR:-$here/build-fuzz}"
  CC=clang CXX=clang++ cmake -S "$here" -B "$dir" -DWEFT_FUZZ=ON -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$dir" --parallel "$jobs"
  local c="$here/tests/corpus"
  declare -A seeds=(
    [fuzz_surface_obj]="$c/surface $c/good/target.obj"
    [fuzz_graph_network]="$c/graph $c/good/graph.obj"
    [fuzz_design_json]="$c/design $c/good/design.json"
    [fuzz_ui_script]="$c/script $c/good/ui.json"
  )
  mkdir -p "$dir/artifacts"
  for t in fuzz_surface_obj fuzz_graph_network fuzz_design_json fuzz_ui_script; do
    local work="$dir/corpus/$t"
    mkdir -p "$work/seed"
    # shellcheck disable=SC2086
    cp -r ${seeds[$t]} "$work/seed/"
    echo "weft fuzz: $t for ${secs} s"
    "$dir/tests/fuzz/$t" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$dir/artifacts/$t-" "$work" "$work/seed" 2>"$dir/$t.log" ||
      { tail -40 "$dir/$t.log" >&2; echo "weft fuzz: $t found a problem (input in $dir/artifacts/)" >&2; exit 1; }
    grep -E "stat::number_of_executed_units|Done [0-9]+ runs" "$dir/$t.log" | sed "s/^/  /" || true
  done
}

cmd="${1:-demo}"
shift || true
case "$cmd" in
  demo)  build_weft; exec "$build/app/weft" demo "$@" ;;
  test)  build_weft; cd "$build"; exec ctest --output-on-failure --parallel "$jobs" "$@" ;;
  build) build_weft ;;
  run)   build_weft; exec "$build/app/weft" "$@" ;;
  sanitize) sanitize "$@" ;;
  fuzz)  fuzz "$@" ;;
  *) echo "usage: ./weft.sh demo|test|build|run|sanitize|fuzz [args]" >&2; exit 2 ;;
esac
