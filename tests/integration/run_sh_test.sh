#!/usr/bin/env bash
# Integration: `./run.sh demo` builds only what the demo runs. Every binary scripts/demo.sh calls from
# build/bin is one of run.sh's demo_targets, and building those targets from nothing compiles no unit
# test, bench or sim (ninja's own command list for the targets, not a timing).
set -euo pipefail
src="$1"; build="$2"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

targets=$(sed -n 's/^demo_targets=(\(.*\))$/\1/p' "$src/run.sh")
check "run.sh names the demo's targets" "[ -n \"\$targets\" ]"
check "run.sh demo builds the demo's targets, not everything" "grep -q '^  demo)  build \"\${demo_targets\[@\]}\"' \"$src/run.sh\""
used=$(grep -o '\$bin/[A-Za-z0-9_-]*' "$src/scripts/demo.sh" | sed 's/^\$bin\///' | sort -u)
for b in $used; do
  check "demo.sh runs $b: run.sh demo builds it" "printf '%s\n' $targets | grep -qx '$b'"
done
# shellcheck disable=SC2086
ninja -C "$build" -t commands $targets > commands.txt 2>/dev/null || { echo "FAIL: ninja -t commands $targets"; exit 1; }
check "the demo's build compiles flarerig and flarerigd" "grep -q 'cli/main.cpp' commands.txt && grep -q 'flarerigd/main.cpp' commands.txt"
check "the demo's build compiles no unit test, bench or sim main" \
  "! grep -qE 'tests/unit/|bench/|firmware_sim_main|ptpip_camera_main' commands.txt"
echo "run.sh demo: $(grep -c -- ' -c ' commands.txt) compile commands (all targets: $(ninja -C "$build" -t commands all 2>/dev/null | grep -c -- ' -c '))"
echo "run_sh_test: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
