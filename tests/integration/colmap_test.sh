#!/usr/bin/env bash
# Integration (issue #15 part 5): a multi-view sequence shot by the real flarerigd --sim on its slider,
# exported by the real flarerig (--layout colmap), reconstructed by the real COLMAP on the CPU —
# feature_extractor with the exported intrinsics, exhaustive_matcher, mapper — and every view must be
# registered. Also checks the nerfstudio layout's transforms.json against the sequence.
set -uo pipefail
bin="$1"
views=${VIEWS:-5}
command -v colmap > /dev/null || { echo "colmap is not installed (apt-get install colmap)"; exit 1; }
work=$(mktemp -d)
daemon=
cleanup() { [ -n "$daemon" ] && kill "$daemon" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }
export QT_QPA_PLATFORM=offscreen

root=$work/root; sock=$work/d.sock
mkdir -p "$root"
"$bin/flarerigd" --root "$root" --sim --sim-size 1024x683 --socket "$sock" 2>> "$work/flarerigd.log" &
daemon=$!
for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.05; done
F() { "$bin/flarerig" --socket "$sock" "$@"; }
F session start --kind multiview --operator colmap --views "$views" --slider sim --step-mm 100 > /dev/null
for _ in $(seq 600); do
  s=$(F status --json 2>/dev/null | jq -r .state)
  case "$s" in
    done) break ;;
    awaiting_operator) F confirm > /dev/null 2>&1 ;;
    suspended|paused) F resume > /dev/null 2>&1 ;;
    aborted|idle) break ;;
    *) sleep 0.1 ;;
  esac
done
check "the sim sequence finished with $views views" "[ \"\$(sqlite3 $root/catalog.sqlite 'SELECT count(*) FROM view_capture WHERE accepted = 1')\" = $views ]"
kill "$daemon"; wait "$daemon" 2>/dev/null; daemon=

out=$work/colmap
"$bin/flarerig" export --root "$root" --out "$out" --layout colmap > "$work/export.txt"
check "export --layout colmap: $views images and a cameras.txt" "[ \$(ls $out/images | wc -l) = $views ] && [ -s $out/cameras.txt ]"
# cameras.txt: CAMERA_ID MODEL WIDTH HEIGHT f cx cy; the sim is a 35 mm lens on a 36 mm wide sensor.
read -r _ model width height f cx cy < <(grep -v '^#' "$out/cameras.txt")
check "cameras.txt: SIMPLE_PINHOLE 1024x683, f = 1024 * 35 / 36 px" \
  "[ $model = SIMPLE_PINHOLE ] && [ $width = 1024 ] && [ $height = 683 ] && awk 'BEGIN { exit !(($f - 1024 * 35 / 36) ^ 2 < 1e-6) }'"

# The export's own run_colmap.sh, as a user runs it: feature_extractor with the exported intrinsics,
# exhaustive_matcher, mapper with the flags a slider sequence needs (COLMAP's defaults fail on it with
# "No good initial image pair found"), model_converter to text.
check "export --layout colmap: run_colmap.sh, executable, with the slider's flags and the exported intrinsics" \
  "[ -x $out/run_colmap.sh ] && grep -q -- '--Mapper.init_min_tri_angle 2' $out/run_colmap.sh && grep -q -- '--Mapper.ba_refine_focal_length 0' $out/run_colmap.sh && grep -q -- \"--ImageReader.camera_params \$f,\$cx,\$cy\" $out/run_colmap.sh"
check "export prints the script to run" "grep -q 'run_colmap.sh' '$work/export.txt'"
(cd "$work" && sh "$out/run_colmap.sh" "$work/recon") > "$work/mapper.log" 2>&1
# images.txt: two lines per registered image (pose + NAME, then its 2D points).
registered=$(grep -v '^#' "$work/recon/text/images.txt" 2>/dev/null | awk 'NR % 2 == 1 { print $10 }' | sort -u | wc -l)
echo "colmap: $registered of $views views registered; $(grep -c . "$work/recon/text/points3D.txt" 2>/dev/null) points"
check "COLMAP registered every exported view ($registered of $views)" "[ $registered = $views ]"
check "run_colmap.sh says how many views it registered" "grep -q \"registered $views of $views views\" '$work/mapper.log'"
check "COLMAP kept the exported focal length" "grep -v '^#' $work/recon/text/cameras.txt | awk '{ exit !((\$5 - $f) ^ 2 < 1e-3) }'"
[ "$registered" = "$views" ] || tail -20 "$work/mapper.log"

ns=$work/ns
"$bin/flarerig" export --root "$root" --out "$ns" --layout nerfstudio > /dev/null
check "export --layout nerfstudio: transforms.json with the intrinsics and one frame per view, slider poses 0.1 m apart" \
  "[ \"\$(jq '.frames | length' $ns/transforms.json)\" = $views ] && [ \"\$(jq '.frames[1].transform_matrix[0][3] - .frames[0].transform_matrix[0][3]' $ns/transforms.json)\" = 0.1 ] && jq -e '.fl_x > 990 and .w == 1024' $ns/transforms.json > /dev/null"

echo "colmap: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
