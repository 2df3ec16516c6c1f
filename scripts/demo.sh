#!/usr/bin/env bash
# The main job on simulated hardware: starts flarerigd --sim on a fresh dataset root and drives a whole
# operator session through the real CLI — 2 scenes, 3 degradations, 2 shots each, one camera bump (the
# shot is rejected and the GT re-shot) and one camera disconnect (suspended, then resumed) — then prints
# the catalogue summary. FLARERIG_DEMO_ROOT=DIR keeps the dataset somewhere of your choosing.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="$here/build/bin"
root="${FLARERIG_DEMO_ROOT:-$(mktemp -d /tmp/flarerig-demo.XXXXXX)}"
mkdir -p "$root"  # FLARERIG_DEMO_ROOT may name a folder that does not exist yet
sock="$root/flarerigd.sock"
"$bin/flarerigd" --root "$root" --sim --socket "$sock" --sim-faults "disconnect@5,bump@11" 2> "$root/flarerigd.log" &
daemon=$!
watcher=
trap 'kill $daemon $watcher 2>/dev/null || true' EXIT
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.1; done
F=("$bin/flarerig" --socket "$sock")

echo "== flarerigd --sim on $root (log: $root/flarerigd.log)"
"${F[@]}" watch | grep --line-buffered -v '^state: idle' &  # live prompts, shots and verdicts, as an operator would see them
watcher=$!
sleep 0.3
"${F[@]}" session start --operator demo --scenes 2 --degradations 3 --shots 2 --notes "run.sh demo" > /dev/null
kinds=(oil dust fingerprint)
regt_done=0
while :; do
  s=$("${F[@]}" status --json)
  state=$(jq -r .state <<<"$s")
  case "$state" in
    done|aborted) break ;;
    running) sleep 0.2 ;;
    suspended) echo "   [operator] the camera cable was out: plugging it back in, resume"; "${F[@]}" resume > /dev/null ;;
    awaiting_operator)
      prompt=$(jq -r .prompt.kind <<<"$s")
      deg=$(jq -r .progress.degradation <<<"$s")
      case "$prompt" in
        degrade)
          echo "   [operator] applied ${kinds[$((deg - 1))]}"
          "${F[@]}" confirm --degradation "${kinds[$((deg - 1))]}" --note "demo: ${kinds[$((deg - 1))]} smear" > /dev/null ;;
        undetermined) echo "   [operator] the check could not tell: retake"; "${F[@]}" retake > /dev/null ;;
        rejected)
          if [ $regt_done -eq 0 ]; then
            echo "   [operator] the tripod was bumped: re-shoot the GT"; regt_done=1; "${F[@]}" regt > /dev/null
          else
            "${F[@]}" retake > /dev/null
          fi ;;
        *) echo "   [operator] done: $prompt"; "${F[@]}" confirm > /dev/null ;;
      esac ;;
    *) echo "unexpected state $state"; exit 1 ;;
  esac
done
sleep 0.3
kill $watcher 2>/dev/null || true
echo
echo "== PSF similarity calibration run on the same daemon: the sim plate moves a point source over a"
echo "   3x2 grid, dark + 3-exposure bracket at each point, oil on the lens"
"${F[@]}" calibrate --lens-state oil --grid 3x2 --brackets 1/10000,1/100,1 --settle-ms 0
"$bin/flarerig" catalog calibrations --root "$root"
echo "   heatmap and contact sheet: $root/calibrations/c0001/{heatmap,contact_sheet}.png"
echo
echo "== catalogue"
"$bin/flarerig" catalog stats --root "$root"
echo
echo "dataset: $root"
echo "pairs:   sqlite3 $root/catalog.sqlite \"SELECT verdict, reason FROM pair\""
