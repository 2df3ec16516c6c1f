#!/usr/bin/env bash
# The main job on simulated hardware: a scripted capture (clean GT, three degradations, one bumped shot)
# into a fresh dataset root, then the catalogue summary. Extra arguments go to `flarerig demo`.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$here/build/bin/flarerig"
root="${FLARERIG_DEMO_ROOT:-$(mktemp -d /tmp/flarerig-demo.XXXXXX)}"
"$bin" demo --root "$root" "$@"
echo
"$bin" catalog stats --root "$root"
