#!/usr/bin/env bash
# Integration: the PTP/IP camera simulator as a process, driven by the stock gphoto2 CLI (it must agree
# that this is a camera: summary, set/get config, a refused value, capture and download) and by
# flarerigd through the real libgphoto2 (--camera gphoto2:ptpip:127.0.0.1:P:P), a whole session.
set -uo pipefail
bin="$1"
work=$(mktemp -d)
export HOME="$work/home"  # libgphoto2 writes $HOME/.gphoto/settings
mkdir -p "$HOME"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; rm -rf "$work"; }
trap cleanup EXIT
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

"$bin/flarerig-ptpip-camera" --port 0 --size 384x256 > "$work/cam.out" 2> "$work/cam.err" &
pids+=($!)
for _ in $(seq 100); do grep -q listening "$work/cam.out" && break; sleep 0.05; done
port=$(sed -n 's/^listening on //p' "$work/cam.out")
check "the simulator listens and prints its gphoto2 port" "[[ '$port' == ptpip:127.0.0.1:* ]]"
G() { timeout 20 gphoto2 --port "$port" --camera "PTP/IP Camera" "$@"; }

G --summary > "$work/summary.txt" 2>&1
check "gphoto2 --summary: the model, serial, storage and the six properties" \
  "grep -q 'Model: flarerig PTP/IP sim' '$work/summary.txt' && grep -q 'Serial Number: FRPTPIP0001' '$work/summary.txt' && grep -q 'Generic Image Capture' '$work/summary.txt' && [ \$(grep -c '(readwrite)' '$work/summary.txt') -eq 6 ]"
G --set-config iso=400 > /dev/null 2>&1; rc=$?
G --get-config iso > "$work/iso.txt" 2>&1
check "gphoto2 --set-config iso=400 sticks (read back with --get-config)" "[ $rc -eq 0 ] && grep -q 'Current: 400' '$work/iso.txt'"
G --set-config iso=123 > "$work/bad.txt" 2>&1; rc=$?
check "gphoto2 --set-config iso=123 is refused by the camera (0x201c)" "[ $rc -ne 0 ] && grep -qi '0x201c' '$work/bad.txt'"
G --set-config shutterspeed=0.0100s > /dev/null 2>&1
G --get-config shutterspeed > "$work/shutter.txt" 2>&1
check "gphoto2 sets the exposure time (1/10000 s units)" "grep -q 'Current: 0.0100s' '$work/shutter.txt'"
(cd "$work" && G --capture-image-and-download > "$work/cap.txt" 2>&1); rc=$?
check "gphoto2 --capture-image-and-download: a 16-bit TIFF arrives" \
  "[ $rc -eq 0 ] && [ -s '$work/IMG_0001.TIF' ] && [ \"\$(head -c 4 '$work/IMG_0001.TIF' | od -An -tx1 | tr -d ' ')\" = 49492a00 ]"
"$bin/flarerig" check-static "$work/IMG_0001.TIF" "$work/IMG_0001.TIF" --json > "$work/cs.json" 2> /dev/null
check "flarerig reads the camera's TIFF (check-static of the frame against itself: static)" "jq -e '.static == true and (.dx | fabs) < 0.01 and (.dy | fabs) < 0.01 and (.light_sources | length) > 0' '$work/cs.json' > /dev/null"

# A whole capture session on flarerigd through libgphoto2.
sock="$work/d.sock"
"$bin/flarerigd" --root "$work/ds" --camera "gphoto2:$port" --socket "$sock" 2> "$work/d.log" &
pids+=($!)
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.05; done
F() { "$bin/flarerig" --socket "$sock" "$@"; }
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
for _ in $(seq 300); do
  s=$(F status --json 2>/dev/null) || break
  case $(jq -r .state <<<"$s") in
    done|aborted|suspended|idle) break ;;
    awaiting_operator) if [ "$(jq -r .prompt.kind <<<"$s")" = degrade ]; then F confirm --degradation dust > /dev/null; else F confirm > /dev/null; fi ;;
    *) sleep 0.1 ;;
  esac
done
sql() { sqlite3 "$work/ds/catalog.sqlite" "$1"; }
check "flarerigd --camera gphoto2:ptpip: the session finishes" "[ \"\$(F status --json | jq -r .state)\" = done ]"
check "gphoto2 session: 1 GT + 4 flare shots catalogued as .tif, 4 pairs accepted" \
  "[ \"\$(sql \"SELECT count(*) FROM capture WHERE path LIKE '%.tif'\")/\$(sql \"SELECT count(*) FROM pair WHERE verdict='accepted'\")\" = 5/4 ]"
check "gphoto2 session: the camera's model and serial are in the catalogue" "[ \"\$(sql 'SELECT model || \"/\" || serial FROM camera')\" = 'PTP/IP Camera/FRPTPIP0001' ]"

echo "ptpip: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
