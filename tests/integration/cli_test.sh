#!/usr/bin/env bash
# Integration: the real flarerig binary on sim frames: render, check-static (JSON, overlay, exit codes,
# bad input), demo (catalogue with correct pairs and a flagged bump), catalog stats.
set -euo pipefail
bin="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

"$bin" --help | grep -q "check-static" ; check "help lists check-static" true
"$bin" sim render --out gt.png --lens clean --seed 4 --size 640x480 >/dev/null
"$bin" sim render --out flare.png --lens oil --seed 4 --size 640x480 >/dev/null
"$bin" sim render --out bumped.png --lens oil --seed 4 --size 640x480 --shift 3 -1 --json > render.json
check "render json lists light sources" "[ \$(jq '.light_sources | length' render.json) -gt 0 ]"

set +e
"$bin" check-static gt.png flare.png --json --overlay ov.png > static.json; rc_static=$?
"$bin" check-static gt.png bumped.png --json > bumped.json; rc_bumped=$?
"$bin" check-static gt.png missing.png 2> missing.err; rc_missing=$?
echo "garbage" > corrupt.png
"$bin" check-static gt.png corrupt.png 2> corrupt.err; rc_corrupt=$?
"$bin" sim render --out small.png --size 320x240 >/dev/null
"$bin" check-static gt.png small.png 2> size.err; rc_size=$?
"$bin" sim render --out x.png --size 12x12 2> size_arg.err; rc_size_arg=$?
set -e
check "static pair exits 0" "[ $rc_static -eq 0 ]"
check "static json says static" "[ \$(jq .static static.json) = true ]"
for key in dx dy rotation_deg confidence scene_change static elapsed_ms; do
  check "json has $key" "jq -e 'has(\"$key\")' static.json >/dev/null"
done
check "overlay written" "[ -s ov.png ]"
check "bumped pair exits 10" "[ $rc_bumped -eq 10 ]"
check "bumped dx measured" "jq -e '((.dx - 3) | fabs) < 0.1 and ((.dy + 1) | fabs) < 0.1' bumped.json >/dev/null"
check "missing file: exit 3 and one line" "[ $rc_missing -eq 3 ] && [ \$(wc -l < missing.err) -eq 1 ] && grep -q 'no such file' missing.err"
check "corrupt file: exit 2" "[ $rc_corrupt -eq 2 ] && grep -q 'not an image' corrupt.err"
check "size mismatch: exit 2" "[ $rc_size -eq 2 ] && grep -q 'size mismatch' size.err"
check "bad --size: clear error" "[ $rc_size_arg -ne 0 ] && grep -q 'WxH' size_arg.err"

"$bin" demo --root ds --size 640x427 --json > demo.json
check "demo: 6 pairs" "jq -e '.pairs.accepted + .pairs.rejected == 6' demo.json >/dev/null"
check "demo: bumped shot (5) and after are rejected, earlier accepted" \
  "[ \"\$(jq -c '[.shots[] | select(.kind == \"flare\") | .accepted]' demo.json)\" = '[true,true,true,false,false,false]' ]"
"$bin" catalog stats --root ds --json > stats.json
check "stats: captures by kind" "jq -e '.captures.gt == 1 and .captures.flare == 6' stats.json >/dev/null"
check "catalogue integrity" "[ \$(sqlite3 ds/catalog.sqlite 'PRAGMA integrity_check') = ok ]"
check "files on disk match rows" "[ \$(find ds/sessions -name '*.png' | wc -l) -eq \$(sqlite3 ds/catalog.sqlite 'SELECT count(*) FROM capture') ]"
set +e; "$bin" catalog stats --root nowhere 2> nocat.err; rc_nocat=$?; set -e
check "stats on a missing root: exit 3" "[ $rc_nocat -eq 3 ] && grep -q 'no catalogue' nocat.err"

echo "cli: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
