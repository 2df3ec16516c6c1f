#!/usr/bin/env bash
# Speed against error: prints the Markdown tables of bench/RESULTS.md. Extra arguments go to
# flarerig_bench (--quick for a smoke run, --only static|render|diagnose, --pairs N, --no-24mp).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "commit:  $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo unknown)"
echo
exec "$here/build/bin/flarerig_bench" "$@"
