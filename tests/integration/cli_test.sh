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

"$bin" --help > help.txt  # into a file: `| grep -q` would SIGPIPE the writer, and pipefail stop the script
check "help lists check-static" "grep -q check-static help.txt"
"$bin" sim render --out gt.png --lens clean --seed 4 --size 640x480 >/dev/null
"$bin" sim render --out flare.png --lens oil --seed 4 --size 640x480 >/dev/null
"$bin" sim render --out bumped.png --lens oil --seed 4 --size 640x480 --shift 3 -1 --json > render.json
check "render json lists light sources" "[ \$(jq '.light_sources | length' render.json) -gt 0 ]"

set +e
"$bin" check-static gt.png flare.png --json --overlay ov.png > static.json; rc_static=$?
"$bin" check-static gt.png bumped.png --json > bumped.json; rc_bumped=$?
"$bin" check-static gt.png flare.png --json --k-sigma 100 > undetermined.json; rc_undetermined=$?
"$bin" check-static gt.png missing.png 2> missing.err; rc_missing=$?
echo "garbage" > corrupt.png
"$bin" check-static gt.png corrupt.png 2> corrupt.err; rc_corrupt=$?
"$bin" sim render --out small.png --size 320x240 >/dev/null
"$bin" check-static gt.png small.png 2> size.err; rc_size=$?
"$bin" sim render --out x.png --size 12x12 2> size_arg.err; rc_size_arg=$?
set -e
check "static pair exits 0" "[ $rc_static -eq 0 ]"
check "static json says static" "[ \$(jq .static static.json) = true ]"
for key in dx dy rotation_deg confidence scene_change static verdict sigma_px advice elapsed_ms; do
  check "json has $key" "jq -e 'has(\"$key\")' static.json >/dev/null"
done
check "overlay written" "[ -s ov.png ]"
check "static json: verdict static, sigma measured" "jq -e '.verdict == \"static\" and .sigma_px > 0 and .sigma_px < 0.1' static.json >/dev/null"
check "undetermined (k sigma wider than the limit) exits 11 with advice" "[ $rc_undetermined -eq 11 ] && jq -e '.verdict == \"undetermined\" and (.advice | length) > 0' undetermined.json >/dev/null"
check "bumped json says moved" "[ \$(jq -r .verdict bumped.json) = moved ]"
check "bumped pair exits 10" "[ $rc_bumped -eq 10 ]"
check "bumped dx measured" "jq -e '((.dx - 3) | fabs) < 0.1 and ((.dy + 1) | fabs) < 0.1' bumped.json >/dev/null"
check "missing file: exit 3 and one line" "[ $rc_missing -eq 3 ] && [ \$(wc -l < missing.err) -eq 1 ] && grep -q 'no such file' missing.err"
check "corrupt file: exit 2" "[ $rc_corrupt -eq 2 ] && grep -q 'not an image' corrupt.err"
check "size mismatch: exit 2" "[ $rc_size -eq 2 ] && grep -q 'size mismatch' size.err"
check "bad --size: clear error" "[ $rc_size_arg -ne 0 ] && grep -q 'WxH' size_arg.err"

"$bin" demo --root ds --size 640x427 --json > demo.json
check "demo: 6 pairs" "jq -e '.pairs.accepted + .pairs.rejected == 6' demo.json >/dev/null"
# The fingerprint series: its shot 2 was captured while the bumped shot 1 was checked, so it is kept as
# rejected and never paired (the script then skips shot 1), and shot 2 is shot again (still bumped).
check "demo: bumped shot (5) and after are rejected, earlier accepted" \
  "[ \"\$(jq -c '[.shots[] | select(.kind == \"flare\") | .accepted]' demo.json)\" = '[true,true,true,false,false,false,false]' ]"
"$bin" catalog stats --root ds --json > stats.json
check "stats: captures by kind" "jq -e '.captures.gt == 1 and .captures.flare == 7' stats.json >/dev/null"
# catalog show: sentences by default, the record with --json.
"$bin" catalog show --root ds --pair 1 > show.txt
"$bin" catalog show --root ds --pair 1 --json > show.json
"$bin" catalog show --root ds 1 > show_cap.txt
check "catalog show --pair: readable lines (verdict, degradation with its note, shift, both captures), --json the record" \
  "grep -q '^pair 1: accepted' show.txt && grep -q 'degradation 1 oil' show.txt && grep -q 'static check: shift' show.txt && grep -q '^  GT     capture' show.txt && grep -q '^  flare  capture' show.txt && ! grep -q '{' show.txt && jq -e '.pair_id == 1 and .gt.kind == \"gt\"' show.json > /dev/null"
check "catalog show CAPTURE: its file, settings, light sources and pairs" "grep -q '^capture 1: gt' show_cap.txt && grep -q 'light sources: ' show_cap.txt && grep -q '^  pair 1: accepted' show_cap.txt"
check "catalogue integrity" "[ \$(sqlite3 ds/catalog.sqlite 'PRAGMA integrity_check') = ok ]"
check "files on disk match rows" "[ \$(find ds/sessions -name '*.png' | wc -l) -eq \$(sqlite3 ds/catalog.sqlite 'SELECT count(*) FROM capture') ]"
# reflect fuse --sequence: a catalogued sequence instead of view files; bad input refused with its reason.
set +e
"$bin" reflect fuse --sequence 1 --root ds --views gt.png flare.png bumped.png 2> rf_both.err; rc_rf_both=$?
"$bin" reflect fuse --sequence 1 --root ds --out x.tiff 2> rf_out.err; rc_rf_out=$?
"$bin" reflect fuse --sequence 1 2> rf_noroot.err; rc_rf_noroot=$?
"$bin" reflect fuse --sequence 1 --root ds 2> rf_unknown.err; rc_rf_unknown=$?
"$bin" reflect fuse --sequence 1 --root nowhere 2> rf_nocat.err; rc_rf_nocat=$?
"$bin" reflect fuse --reference 1 2> rf_nothing.err; rc_rf_nothing=$?
set -e
check "reflect fuse: --sequence with --views or --out is exit 2, naming the clash" \
  "[ $rc_rf_both -eq 2 ] && grep -q -- '--views excludes --sequence' rf_both.err && [ $rc_rf_out -eq 2 ] && grep -q -- '--out excludes --sequence' rf_out.err"
check "reflect fuse: --sequence without --root is exit 2" "[ $rc_rf_noroot -eq 2 ] && grep -q 'requires --root' rf_noroot.err"
check "reflect fuse: an unknown sequence is exit 3 and says what there is, nothing written" \
  "[ $rc_rf_unknown -eq 3 ] && grep -q 'no multi-view sequence 1 in the catalogue (it has none)' rf_unknown.err && [ ! -e ds/fused ]"
check "reflect fuse: no catalogue at --root is exit 3" "[ $rc_rf_nocat -eq 3 ] && grep -q 'no catalogue at nowhere' rf_nocat.err && [ ! -e nowhere ]"
check "reflect fuse: neither views nor a sequence is exit 2 with both ways" "[ $rc_rf_nothing -eq 2 ] && grep -q -- '--sequence ID --root R' rf_nothing.err"
"$bin" reflect list --root ds --json > rl.json; rc_rl=$?
check "reflect list on a dataset without sequences: an empty array" "[ $rc_rl -eq 0 ] && jq -e 'length == 0' rl.json > /dev/null"
set +e; "$bin" catalog stats --root nowhere 2> nocat.err; rc_nocat=$?; set -e
check "stats on a missing root: exit 3" "[ $rc_nocat -eq 3 ] && grep -q 'no catalogue' nocat.err"
# report: one HTML file with the counts and every pair's pictures inlined; its thumbnail cache (ROOT/.cache)
# is invisible to verify.
"$bin" report --root ds --session 1 --out report.html > report.out
check "report: counts as the demo, GT + flare of every pair inlined, nothing to fetch" \
  "grep -q \"\$(jq .pairs.accepted demo.json) accepted\" report.html && [ \$(grep -o \"src='data:image/jpeg;base64,\" report.html | wc -l) -eq 12 ] && ! grep -q \"src='/\" report.html"
check "report: thumbnails cached, verify still clean" "ls ds/.cache/thumbs/*.jpg > /dev/null && \"$bin\" catalog verify --root ds > /dev/null"
set +e; "$bin" report --root ds --session 9 --out r9.html 2> r9.err; rc_r9=$?; set -e
check "report: an unknown session is exit 3, nothing written" "[ $rc_r9 -eq 3 ] && grep -q 'no capture session 9' r9.err && [ ! -e r9.html ]"


# synth: sim templates on sim-rendered backgrounds; bad input refused with exit 2 before any work.
mkdir -p syn_bg syn_empty && cp gt.png syn_bg/a.png && echo junk > syn_bg/z.png
"$bin" synth --backgrounds syn_bg --scattering sim --reflective sim --variant rp --count 3 --size 256 --seed 5 --out syn --json --quiet > syn.json
check "synth: 3 pairs, every folder filled, junk background listed" \
  "jq -e '.written == 3' syn.json >/dev/null && [ \$(ls syn/input syn/gt syn/flare syn/mask | grep -c png) -eq 12 ] && jq -e '.skipped[0].file | endswith(\"z.png\")' syn/manifest.json >/dev/null"
check "synth: meta records ghosts with ratios and template hashes" "jq -e '(.ghosts | length) > 0 and (.ghosts[0].k != null) and (.templates[0].sha256 | length) == 64' syn/meta/000000.json >/dev/null"
"$bin" synth --backgrounds syn_bg --scattering sim --reflective sim --variant rp --count 3 --size 256 --seed 5 --out syn --json --quiet > syn2.json
check "synth: re-run resumes (nothing rewritten)" "jq -e '.written == 0 and .already_complete == 3' syn2.json >/dev/null"
set +e
"$bin" synth --backgrounds syn_empty --scattering sim --count 1 --seed 1 --out syn_x 2> syn_empty.err; rc_syn_empty=$?
"$bin" synth --backgrounds syn_bg --scattering sim --count 1 --size 4096 --seed 1 --out syn_x 2> syn_size.err; rc_syn_size=$?
"$bin" synth --backgrounds syn_bg --scattering sim --variant mrp --count 1 --seed 1 --out syn_x 2> syn_refl.err; rc_syn_refl=$?
set -e
check "synth: empty folder, size too large, no reflective for mrp: exit 2, nothing written" \
  "[ $rc_syn_empty -eq 2 ] && [ $rc_syn_size -eq 2 ] && [ $rc_syn_refl -eq 2 ] && grep -q 'larger than the backgrounds' syn_size.err && grep -q 'needs reflective' syn_refl.err && [ ! -e syn_x ]"
# Ctrl-C (SIGINT) in a long run: it stops after the pair being made, says how many are complete and that a
# re-run resumes (exit 130, no manifest yet); the re-run makes only the rest.
# SIGINT once the first pair is on disk (not after a fixed time: a loaded machine may not have made one yet).
"$bin" synth --backgrounds syn_bg --scattering sim --variant base --count 400 --size 256 --seed 6 --out syn_int --quiet \
  > syn_int.out 2> syn_int.err &
syn_pid=$!
for _ in $(seq 1 600); do
  [ -n "$( (ls syn_int/meta 2>/dev/null || true) | head -1)" ] && break
  sleep 0.1
done
kill -INT "$syn_pid" 2>/dev/null || true
wait "$syn_pid" && rc_int=0 || rc_int=$?
n_int=$( (ls syn_int/meta 2>/dev/null || true) | wc -l)
check "synth Ctrl-C: exit 130, 'N of 400 pair(s) complete' = the metas written, re-run resumes, no manifest" \
  "[ $rc_int -eq 130 ] && [ $n_int -gt 0 ] && [ $n_int -lt 400 ] && grep -q \"synth interrupted: $n_int of 400 pair(s) complete\" syn_int.err && grep -q 'Run the same command again to resume' syn_int.err && [ ! -e syn_int/manifest.json ]"
"$bin" synth --backgrounds syn_bg --scattering sim --variant base --count $((n_int + 2)) --size 256 --seed 6 --out syn_int --quiet --json > syn_int2.json
check "synth after Ctrl-C: the re-run keeps the $n_int complete pairs and makes the rest" "jq -e '.already_complete == $n_int and .written == 2' syn_int2.json > /dev/null"
"$bin" synth --backgrounds syn_bg --scattering sim --reflective sim --size 256 --seed 5 --preview --out sheet.png > /dev/null
check "synth --preview writes a sheet" "[ -s sheet.png ]"
"$bin" synth --backgrounds syn_bg --scattering catalog:ds --reflective sim --variant mrp --isp --count 2 --size 256 --seed 5 --out syn_cat --json --quiet > syn_cat.json
check "synth --scattering catalog:ROOT: real flare templates with pair id and hashes; --isp recorded" \
  "jq -e '.written == 2' syn_cat.json >/dev/null && jq -e '(.templates[0].id | startswith(\"catalog:pair:\")) and (.templates[0].origin.pair_id | type) == \"number\" and (.templates[0].origin.flare.sha256 | length) == 64 and .isp.exposure > 0' syn_cat/meta/000000.json >/dev/null"
set +e
"$bin" synth --backgrounds syn_bg --scattering catalog:ds --reflective catalog:ds --variant rp --count 1 --size 256 --seed 1 --out syn_x 2> syn_catrefl.err; rc_syn_catrefl=$?
set -e
check "synth: --reflective catalog:ROOT without a stored ghost analysis is exit 2 before any work, naming the command" "[ $rc_syn_catrefl -eq 2 ] && grep -q 'ghosts analyze --capture' syn_catrefl.err && [ ! -e syn_x ]"
for gt in $(sqlite3 ds/catalog.sqlite "SELECT DISTINCT gt_capture_id FROM pair WHERE verdict = 'accepted'"); do
  "$bin" ghosts analyze --capture "$gt" --root ds --json > /dev/null
done
"$bin" synth --backgrounds syn_bg --scattering catalog:ds --reflective catalog:ds --variant rp --count 2 --size 256 --seed 1 --out syn_catg --json --quiet > syn_catg.json
check "synth --reflective catalog:ROOT after ghosts analyze --capture: ghosts of the catalogue, with their capture and k" \
  "jq -e '.written == 2' syn_catg.json >/dev/null && jq -e '[.templates[] | select(.kind == \"reflective\")][0] | (.id | startswith(\"catalog:capture:\")) and (.origin.ghosts[0].k | type) == \"number\" and .origin.mode == \"image\"' syn_catg/meta/000000.json >/dev/null"

# synth --backgrounds catalog:ROOT: the accepted pairs' GTs, linear, exposure-normalised, recorded by capture and hash.
"$bin" synth --backgrounds catalog:ds --scattering catalog:ds --reflective sim --variant rp --light-source remove --count 2 --size 256 --seed 3 --out syn_catbg --json --quiet > syn_catbg.json
catbg_cap=$(jq .background.capture_id syn_catbg/meta/000000.json)
catbg_sha=$(jq -r .background.sha256 syn_catbg/meta/000000.json)
check "synth --backgrounds catalog:ROOT: an accepted pair's GT capture, linear, its catalogued SHA-256 and exposure scale in the meta" \
  "jq -e '.written == 2' syn_catbg.json >/dev/null && jq -e '.background.encoding == \"linear\" and .background.exposure.scale > 0' syn_catbg/meta/000000.json >/dev/null && jq -e '.backgrounds == \"catalog:ds\"' syn_catbg/manifest.json >/dev/null && [ \"\$(sqlite3 ds/catalog.sqlite \"SELECT count(*) FROM pair p JOIN capture c ON c.id = p.gt_capture_id WHERE p.verdict = 'accepted' AND c.id = $catbg_cap AND c.sha256 = '$catbg_sha'\")\" -gt 0 ]"
rm -rf ds_noacc && mkdir ds_noacc && cp ds/catalog.sqlite ds_noacc/ && sqlite3 ds_noacc/catalog.sqlite "UPDATE pair SET verdict = 'rejected'"
set +e
"$bin" synth --backgrounds catalog:ds_noacc --scattering sim --count 1 --seed 1 --out syn_x 2> syn_catnoacc.err; rc_catnoacc=$?
"$bin" synth --backgrounds catalog:nowhere --scattering sim --count 1 --seed 1 --out syn_x 2> syn_catnone.err; rc_catnone=$?
"$bin" synth --scattering sim --count 1 --seed 1 --out syn_x 2> syn_nobg.err; rc_nobg=$?
set -e
check "synth --backgrounds catalog:ROOT: no accepted pair is exit 2, no catalogue exit 3, no --backgrounds names DIR|catalog:ROOT; nothing written" \
  "[ $rc_catnoacc -eq 2 ] && grep -q 'has no accepted pair' syn_catnoacc.err && [ $rc_catnone -eq 3 ] && grep -q 'no catalogue at nowhere' syn_catnone.err && [ $rc_nobg -eq 2 ] && grep -q -- '--backgrounds DIR|catalog:ROOT' syn_nobg.err && [ ! -e syn_x ]"

# Export: never merges silently into a folder of unrelated files.
mkdir -p exp_other && echo mine > exp_other/notes.txt
"$bin" export --root ds --out exp_other > /dev/null 2> exp_other.err && rc_other=0 || rc_other=$?
check "export into a folder of unrelated files: exit 2 naming them, nothing written" \
  "[ $rc_other -eq 2 ] && grep -q 'notes.txt' exp_other.err && grep -q -- '--force' exp_other.err && [ ! -e exp_other/manifest.json ]"
"$bin" export --root ds --out exp_other --force > /dev/null
check "export --force into it: merged, its own file kept" "[ -s exp_other/manifest.json ] && [ -s exp_other/notes.txt ]"
# Another --format into a previous export: refused, then re-encoded with --force; the dataset still verifies.
png_depth() { od -An -tu1 -j24 -N1 "$1" | tr -d ' '; }
"$bin" export --root ds --out exp --format png16 > /dev/null 2> exp16.err
check "export --format png16 (linear) in the flare7k layout: warns that Flare7K's code expects sRGB 8-bit" "grep -q 'warning: --format png16 writes linear light' exp16.err"
"$bin" export --root ds --out exp --format png8 > /dev/null 2> exp2.err && rc_fmt=0 || rc_fmt=$?
check "export --format png8 into a png16 export: exit 2, says --force, manifest and files untouched" \
  "[ $rc_fmt -eq 2 ] && grep -q 'png16' exp2.err && grep -q -- '--force' exp2.err && jq -e '.format == \"png16\"' exp/manifest.json > /dev/null && [ \"\$(png_depth \"\$(ls exp/input/*.png | head -1)\")\" = 16 ]"
"$bin" export --root ds --out exp --format png8 --force --json > exp3.json
check "export --format png8 --force: every file re-encoded to 8 bits, manifest png8" \
  "jq -e '.written == 9 and .unchanged == 0' exp3.json > /dev/null && jq -e '.format == \"png8\" and .complete' exp/manifest.json > /dev/null && [ \"\$(for f in exp/input/*.png exp/gt/*.png; do png_depth \"\$f\"; done | sort -u)\" = 8 ]"
# eval with a prediction for one accepted pair only: the mean says it covers one, the rest are named, exit 5 (README).
mkdir -p pred && cp "$(ls exp/gt/*.png | head -1)" pred/
acc=$(jq .pairs.accepted demo.json)
"$bin" eval --root ds --pred pred > eval.txt 2> eval.err && rc_eval=0 || rc_eval=$?
check "eval with missing predictions: 'mean of 1 pair(s)', the others named, exit 5 with the reason" \
  "[ $rc_eval -eq 5 ] && grep -q '^mean of 1 pair(s)' eval.txt && [ \$(grep -c '^no prediction for' eval.txt) -eq $((acc - 1)) ] && grep -q '$((acc - 1)) of $acc pair(s) have no prediction' eval.err"
"$bin" catalog verify --root ds > verify_after_export.txt 2>&1 && rc_ver=0 || rc_ver=$?
check "catalog verify after the re-export: the dataset's own files (hard-linked by the first export) still verify" "[ $rc_ver -eq 0 ]"
# --crop on frames it does not divide: cover (default) overlaps the last row/column and says so; drop counts.
"$bin" export --root ds --out expc --crop 256 > expc.txt
check "export --crop 256 on 640x427: cover, the last row overlaps, said out loud and in the manifest" \
  "grep -q 'last row overlaps by 85 px' expc.txt && jq -e '.crop_policy == \"cover\" and .entries[0].tiles.rows == 2 and .entries[0].tiles.columns == 3' expc/manifest.json > /dev/null"
"$bin" export --root ds --out expd --crop 256 --crop-policy drop > expd.txt
check "export --crop-policy drop: the px dropped are printed and in the manifest" \
  "grep -q '128 px at the right dropped, 171 px at the bottom dropped' expd.txt && jq -e '.entries[0].tiles.dropped_bottom_px == 171' expd/manifest.json > /dev/null"
check "export --help explains the crop policy" "\"\$bin\" export --help | grep overlaps > /dev/null"

# The flare7k layout is what Flare7K's code reads: 8-bit sRGB RGB PNGs by default, mask/ with the same names.
png_colour_type() { od -An -tu1 -j25 -N1 "$1" | tr -d ' '; }
"$bin" export --root ds --out f7k > /dev/null 2> f7k.err
check "export (default): input/ gt/ mask/ with the same names, 8-bit RGB PNGs, no warning, the mask colours in the manifest" \
  "[ \"\$(ls f7k/input)\" = \"\$(ls f7k/mask)\" ] && [ \"\$(ls f7k/gt)\" = \"\$(ls f7k/mask)\" ] && [ \"\$(for f in f7k/*/*.png; do echo \$(png_depth \$f)-\$(png_colour_type \$f); done | sort -u)\" = 8-2 ] && [ ! -s f7k.err ] && jq -e '.format == \"png8\" and .mask.colours_rgb.streak == [255,0,0] and .mask.colours_rgb.light_source == [0,0,255] and .mask.colours_rgb.glare == [255,255,0]' f7k/manifest.json > /dev/null"
set +e
"$bin" eval --root ds --baseline --metrics flare7k --json > f7k_base.json; rc_f7k_base=$?
"$bin" eval --root ds --baseline --metrics flare7k > f7k_base.txt
set -e
# 640x427 frames: evaluate.py's masked PSNRs read 10 log10(640*427/512^2) = 0.1807 dB high.
check "eval --metrics flare7k --baseline: PSNR, SSIM, G-PSNR, Global-PSNR and evaluate.py's 512^2 readings, 10 log10(W H / 512^2) apart" \
  "[ $rc_f7k_base -eq 0 ] && jq -e '.metrics == \"flare7k\" and (.images | length) == 3 and .mean.psnr > 10 and .mean.ssim > 0 and .mean.ssim < 1 and .mean.global_psnr > 10 and ([.images[] | select(.g_psnr != null) | ((.evaluate_py.g_psnr - .g_psnr) - 0.18068) | fabs < 0.0001] | all) and ([.images[] | ((.evaluate_py.global_psnr - .global_psnr) - 0.18068) | fabs < 0.0001] | all)' f7k_base.json > /dev/null && grep -q 'evaluate.py on the same files (mask areas / 512^2)' f7k_base.txt"
check "eval --help says how the masked PSNRs differ from evaluate.py on frames that are not 512x512" "\"\$bin\" eval --help | grep -q '10\*log10(W\*H/512^2)'"
# Tiles round-trip: predictions named like the tiles of `export --crop` are found and scored per tile.
mkdir -p tile_pred && cp expc/gt/*.png tile_pred/
set +e
"$bin" eval --root ds --pred tile_pred --metrics flare7k --json > tile_f7k.json; rc_tile_f7k=$?
"$bin" eval --root ds --pred tile_pred --json > tile_lin.json; rc_tile_lin=$?
set -e
check "eval finds the tiles of export --crop by their names (both metric sets): 6 tiles x 3 pairs, the GT tiles score as perfect" \
  "[ $rc_tile_f7k -eq 0 ] && [ $rc_tile_lin -eq 0 ] && jq -e '(.images | length) == 18 and (.missing | length) == 0 and .mean.ssim == 1 and .mean.psnr == 100 and .mean.pairs == 3 and (.images[0].name | test(\"_y00000_x00000$\"))' tile_f7k.json > /dev/null && jq -e '(.pairs | length) == 18 and (.missing | length) == 0 and (.mean.ssim > 0.999)' tile_lin.json > /dev/null"

# Template folders follow Flare7K's loaders: a compound flare without its light source is named (exit 2),
# left out with a warning under --allow-missing.
mkdir -p f7k_tpl/Scattering_Flare/Compound_Flare f7k_tpl/Scattering_Flare/Light_Source
"$bin" sim render --out f7k_tpl/Scattering_Flare/Compound_Flare/a.png --lens oil --seed 2 --size 320x240 > /dev/null
cp f7k_tpl/Scattering_Flare/Compound_Flare/a.png f7k_tpl/Scattering_Flare/Compound_Flare/b.png
"$bin" sim render --out f7k_tpl/Scattering_Flare/Light_Source/a.png --lens clean --seed 2 --size 320x240 > /dev/null
set +e
"$bin" synth --backgrounds syn_bg --scattering f7k_tpl --count 1 --size 256 --seed 1 --quiet --out syn_tpl 2> syn_tpl.err; rc_tpl=$?
"$bin" synth --backgrounds syn_bg --scattering f7k_tpl --count 2 --size 256 --seed 1 --quiet --allow-missing --out syn_tpl2 > /dev/null 2> syn_tpl2.err; rc_tpl2=$?
set -e
check "synth: a template folder's flare without a light source is exit 2 naming it; --allow-missing leaves it out with a warning" \
  "[ $rc_tpl -eq 2 ] && grep -q 'b.png' syn_tpl.err && grep -q -- '--allow-missing' syn_tpl.err && [ ! -e syn_tpl ] && [ $rc_tpl2 -eq 0 ] && grep -q 'warning: .*b.png.*left out' syn_tpl2.err && jq -e '.template_warnings | length == 1' syn_tpl2/manifest.json > /dev/null"

# Command-line mistakes exit 2 (not CLI11's 106/109), a mistyped subcommand gets a suggestion, --help is 0.
set +e
"$bin" sesion start --operator ana > /dev/null 2> typo.err; rc_typo=$?
"$bin" confrim > /dev/null 2> typo2.err; rc_typo2=$?
"$bin" catalog pair --root ds > /dev/null 2> typo3.err; rc_typo3=$?
"$bin" catalog pairs --root ds --no-such-option > /dev/null 2> badopt.err; rc_badopt=$?
"$bin" check-static gt.png > /dev/null 2> missing_arg.err; rc_missing_arg=$?
"$bin" catalog pairs --root ds --sort nowhere > /dev/null 2> badsort.err; rc_badsort=$?
"$bin" catalog stats --rot ds > /dev/null 2> rot.err; rc_rot=$?
"$bin" --help > /dev/null; rc_help=$?
"$bin" session start --help > start_help.txt; rc_start_help=$?
"$bin" session run --help > run_help.txt; rc_run_help=$?
set -e
check "mistyped subcommand: exit 2, did you mean session" "[ $rc_typo -eq 2 ] && grep -q \"did you mean 'flarerig session'\" typo.err"
check "confrim: exit 2, did you mean confirm" "[ $rc_typo2 -eq 2 ] && grep -q \"did you mean 'flarerig confirm'\" typo2.err"
check "catalog pair: did you mean catalog pairs" "[ $rc_typo3 -eq 2 ] && grep -q \"did you mean 'flarerig catalog pairs'\" typo3.err"
check "unknown option, missing argument, bad choice: exit 2" "[ $rc_badopt -eq 2 ] && [ $rc_missing_arg -eq 2 ] && [ $rc_badsort -eq 2 ] && ! grep -q 'did you mean' badopt.err"
check "--help exits 0" "[ $rc_help -eq 0 ] && [ $rc_start_help -eq 0 ] && [ $rc_run_help -eq 0 ]"
check "a mistyped option: exit 2, did you mean --root" "[ $rc_rot -eq 2 ] && grep -q \"'--rot' is not an option of flarerig catalog stats; did you mean '--root'?\" rot.err"
check "session start --help: plan defaults and an example" \
  "grep -Eq -- '--degradations .*=3' start_help.txt && grep -Eq -- '--shots .*=2' start_help.txt && grep -q 'flarerig session start --operator ana' start_help.txt"
check "session run --help: plan defaults and an example" "grep -Eq -- '--scenes .*=1' run_help.txt && grep -q 'flarerig session run --operator ana' run_help.txt"

# --socket and --root before or after the subcommand; FLARERIG_ROOT / FLARERIG_SOCKET; ROOT/flarerigd.sock
# without XDG_RUNTIME_DIR (no daemon runs here: "cannot reach" at the right path proves the parse).
set +e
"$bin" status --socket "$PWD/none.sock" 2> sock_after.err; rc_sock_after=$?
"$bin" --socket "$PWD/none.sock" status 2> sock_before.err; rc_sock_before=$?
"$bin" session start --operator ana --socket "$PWD/none.sock" 2> sock_nested.err; rc_sock_nested=$?
FLARERIG_SOCKET="$PWD/env.sock" "$bin" status 2> sock_env.err; rc_sock_env=$?
env -u XDG_RUNTIME_DIR -u FLARERIG_SOCKET "$bin" status --root "$PWD/ds" 2> sock_root.err; rc_sock_root=$?
env -u XDG_RUNTIME_DIR -u FLARERIG_SOCKET FLARERIG_ROOT="$PWD/ds" "$bin" pause 2> sock_root_env.err; rc_sock_root_env=$?
env -u XDG_RUNTIME_DIR -u FLARERIG_SOCKET -u FLARERIG_ROOT "$bin" status 2> sock_none.err; rc_sock_none=$?
FLARERIG_ROOT=ds "$bin" catalog stats --json > stats_env.json; rc_root_env=$?
"$bin" --root ds catalog stats --json > stats_before.json; rc_root_before=$?
set -e
check "--socket after the subcommand" "[ $rc_sock_after -eq 3 ] && grep -q 'cannot reach flarerigd at $PWD/none.sock' sock_after.err"
check "--socket before the subcommand" "[ $rc_sock_before -eq 3 ] && grep -q 'cannot reach flarerigd at $PWD/none.sock' sock_before.err"
check "--socket after a nested subcommand" "[ $rc_sock_nested -eq 3 ] && grep -q 'none.sock' sock_nested.err"
check "FLARERIG_SOCKET is --socket's default" "[ $rc_sock_env -eq 3 ] && grep -q 'env.sock' sock_env.err"
check "no XDG_RUNTIME_DIR: --root DIR finds DIR/flarerigd.sock" "[ $rc_sock_root -eq 3 ] && grep -q 'at $PWD/ds/flarerigd.sock' sock_root.err"
check "no XDG_RUNTIME_DIR: FLARERIG_ROOT finds it too" "[ $rc_sock_root_env -eq 3 ] && grep -q 'at $PWD/ds/flarerigd.sock' sock_root_env.err"
check "no way to find the daemon: exit 2 saying what to pass" "[ $rc_sock_none -eq 2 ] && grep -q -- '--socket PATH' sock_none.err && grep -q -- '--root DIR' sock_none.err"
check "FLARERIG_ROOT is every --root's default" "[ $rc_root_env -eq 0 ] && jq -e '.captures.flare == 7' stats_env.json > /dev/null"
check "--root before the subcommand" "[ $rc_root_before -eq 0 ] && jq -e '.captures.flare == 7' stats_before.json > /dev/null"

# catalog pairs: --min-shift, --columns, a compact default table.
"$bin" catalog pairs --root ds --verdict all --min-shift 1 --json > moved.json
check "pairs --min-shift: only the bumped shots (3), all >= 1 px" "jq -e 'length == 3 and all(.[]; .shift_px >= 1)' moved.json > /dev/null"
"$bin" catalog pairs --root ds --verdict all --min-shift 1 --max-shift 0.5 --json > empty.json
check "pairs --min-shift with --max-shift: the range between" "jq -e 'length == 0' empty.json > /dev/null"
"$bin" catalog pairs --root ds --verdict all --columns shift_px,pair_id --csv > cols.csv
check "pairs --columns: those columns in that order" "[ \"\$(head -1 cols.csv)\" = shift_px,pair_id ] && [ \$(wc -l < cols.csv) -eq 7 ]"
set +e; "$bin" catalog pairs --root ds --columns pair_id,nope 2> cols.err; rc_cols=$?; set -e
check "pairs --columns with an unknown name: exit 2 listing the known ones" "[ $rc_cols -eq 2 ] && grep -q \"no column 'nope'\" cols.err && grep -q 'flare_path' cols.err"
"$bin" catalog pairs --root ds --verdict all > pairs.txt
check "pairs: compact default, at most 100 characters wide" "[ \$(awk 'length > 100' pairs.txt | wc -l) -eq 0 ] && head -1 pairs.txt | grep -q 'shift_px' && grep -q '(6 rows)' pairs.txt"
"$bin" catalog pairs --root ds --json > pairs_all.json
check "pairs --json: still every column" "jq -e '.[0] | has(\"flare_path\") and has(\"gt_sha256\")' pairs_all.json > /dev/null"

# Plates: the real drivers against the firmware simulators on a pty, through `flarerig plate`.
fwsim="$(dirname "$bin")/flarerig-firmware-sim"
"$fwsim" grbl > grbl.pty & grbl_pid=$!
"$fwsim" psfp > psfp.pty & psfp_pid=$!
for _ in $(seq 50); do [ -s grbl.pty ] && [ -s psfp.pty ] && break; sleep 0.05; done
"$bin" plate --device "grbl:$(cat grbl.pty)" move 10 5 --json > grbl.json 2> grbl.err
check "plate grbl: move homes first, then returns idle at (10, 5)" "jq -e '.x_mm == 10 and .y_mm == 5' grbl.json > /dev/null && grep -q 'homing first' grbl.err"
set +e; "$bin" plate --device "grbl:$(cat grbl.pty)" move 900 0 2> travel.err; rc_travel=$?; set -e
check "plate grbl: outside the travel is a clear error" "[ $rc_travel -eq 2 ] && grep -q 'outside the stage travel' travel.err"
"$bin" plate --device "psfp:$(cat psfp.pty)" status --json > psfp.json 2> /dev/null
check "plate psfp: identity and LED grid from ID?" "jq -e '.model == \"simplate\" and .leds.columns == 8 and .leds.rows == 6' psfp.json > /dev/null"
"$bin" plate --device "psfp:$(cat psfp.pty)" led 13 0.5 > /dev/null 2>&1; rc_led=$?
check "plate psfp: LED by index" "[ $rc_led -eq 0 ]"
set +e; "$bin" plate --device "psfp:$(cat psfp.pty)" led 99 0.5 2> led.err; rc_led99=$?; set -e
check "plate psfp: a missing LED is a clear error" "[ $rc_led99 -eq 2 ] && grep -q 'does not exist' led.err"
set +e; "$bin" plate --device grbl:/dev/ttyUSB-none status 2> none.err; rc_none=$?; set -e
check "plate: an absent port is 'not found' with a hint" "[ $rc_none -eq 3 ] && grep -q 'flarerig devices' none.err"
set +e; "$bin" plate --device "grbl:$(cat psfp.pty)" status 2> wrong.err; rc_wrong=$?; set -e
check "plate: a PSFP board opened as GRBL says so" "[ $rc_wrong -ne 0 ] && grep -q 'GRBL banner' wrong.err"
kill $grbl_pid $psfp_pid 2>/dev/null || true

# PSF similarity: bracketed point-source frames from the sim, analysed like frames from a lab.
"$bin" psf simulate --out psf --lens oil --grid 3x2 --size 512x384 > /dev/null
"$bin" psf analyze --frames psf --positions psf/positions.csv --out psf/result --json > psf.json
check "psf analyze: every position scored, similarity high for one oil pupil" "jq -e '.scored == 6 and .min_log_ncc > 0.97' psf.json > /dev/null"
check "psf analyze: similarity.json, heatmap and contact sheet written" "[ -s psf/result/similarity.json ] && [ -s psf/result/heatmap.png ] && [ -s psf/result/contact_sheet.png ]"
# The same frames with plate positions (mm = (px - 40) / 3.5, a made-up stage): sources found, homography fitted.
awk -F, 'NR == 1 { print "file,exposure_s,plate_x_mm,plate_y_mm"; next } { printf "%s,%s,%.4f,%.4f\n", $1, $2, ($3 - 40) / 3.5, ($4 - 40) / 3.5 }' psf/positions.csv > psf/plate.csv
"$bin" psf analyze --frames psf --positions psf/plate.csv --out psf/plate > /dev/null
check "psf analyze with plate_x_mm,plate_y_mm: same scores, homography RMS < 0.1 px" \
  "jq -e '.summary.scored == 6 and .summary.min_log_ncc > 0.97 and .homography_plate_mm_to_px.rms_px < 0.1 and .homography_plate_mm_to_px.points == 6' psf/plate/similarity.json > /dev/null"
# What Python's csv module or a spreadsheet writes: BOM, CRLF, quoted file names, a blank trailing line.
{ printf '\357\273\277'; awk -F, 'NR == 1 { printf "%s\r\n", $0; next } { printf "\"%s\",%s,%s,%s\r\n", $1, $2, $3, $4 }' psf/positions.csv; printf '\r\n'; } > psf/crlf.csv
"$bin" psf analyze --frames psf --positions psf/crlf.csv --out psf/crlf --json > psf_crlf.json 2> psf_crlf.err || cat psf_crlf.err
check "psf analyze: a CRLF / BOM / quoted positions CSV reads like the plain one" "jq -e '.scored == 6' psf_crlf.json > /dev/null"
printf 'file,exposure_s,x_px,y_px\r\n"p0000-e0.png,0.0001,3.0,3.0\r\n' > psf/openquote.csv
set +e; "$bin" psf analyze --frames psf --positions psf/openquote.csv --out psf/oq 2> oq.err; rc_oq=$?; set -e
check "psf analyze: an unclosed quote is bad input with its line" "[ $rc_oq -eq 2 ] && grep -q 'openquote.csv line 2' oq.err"
printf 'file,exposure_s,where\n' > psf/badhdr.csv
set +e; "$bin" psf analyze --frames psf --positions psf/badhdr.csv --out psf/bad 2> badhdr.err; rc_hdr=$?; set -e
check "psf analyze: a header without positions is a clear error" "[ $rc_hdr -eq 2 ] && grep -q 'plate_x_mm' badhdr.err"
printf 'file,exposure_s,x_px,y_px\np0000-e0.png,0.0001,3.0,3.0\n' > psf/edge.csv
set +e; "$bin" psf analyze --frames psf --positions psf/edge.csv --out psf/edge 2> edge.err; rc_edge=$?; set -e
check "psf analyze: a field with no usable PSF is a clear error" "[ $rc_edge -eq 2 ] && grep -q 'no usable PSF' edge.err"

# A calibration run on the sim lab: plate grid x bracket, catalogued, homography fitted, field analysed.
"$bin" calibrate --root cal --sim --grid 2x2 --settle-ms 0 --json > cal.json 2> /dev/null
check "calibrate --sim: similarity holds for one oil pupil, homography fits" "jq -e '.state == \"done\" and .result.summary.scored == 4 and .result.summary.median_log_ncc > 0.9 and .result.homography_rms_px < 0.5' cal.json > /dev/null"
check "calibrate: 4 x (6 exposures + dark) frames catalogued as psf / dark" "[ \"\$(sqlite3 cal/catalog.sqlite \"SELECT count(*) FROM capture WHERE kind='psf'\")/\$(sqlite3 cal/catalog.sqlite \"SELECT count(*) FROM capture WHERE kind='dark'\")\" = 24/4 ]"
"$bin" catalog calibration 1 --root cal --json > calpts.json
check "catalog calibration: points with plate and image positions and metrics" "jq -e '.points | length == 4 and all(.[]; .log_ncc > 0.9 and .ee80_px > 0 and (.x_px | type) == \"number\" and .plate_x_mm >= 0)' calpts.json > /dev/null"
check "catalog calibration: the field similarity of an oil film on the stop: no decline, no radius (#19)" \
  "jq -e '.field_similarity.threshold == 0.95 and .field_similarity.radius_px == null and .field_similarity.shift_px_per_deg == 0 and (.field_similarity.curve | length) == 3' calpts.json > /dev/null"
# #19: the oil 20 mm in front of the stop: the similarity fades across the lab's grid, d is fitted, the radius flagged.
"$bin" calibrate --root cald --sim --lens-state oil:d=20 --grid 3x2 --brackets 1/10000,1/100,1 --settle-ms 0 > cald.txt 2> cald.err || cat cald.err
"$bin" catalog calibration 1 --root cald --json > caldpts.json
check "calibrate --sim oil:d=20: similarity falls with distance, d fitted, the radius flagged and drawn (accuracy: test_psf_field)" \
  "jq -e '.field_similarity.flagged and .field_similarity.radius_px > 0 and .field_similarity.fitted_d_mm > 0 and .field_similarity.shift_px_per_deg > 0' caldpts.json > /dev/null && grep -q 'FLAGGED' cald.txt && grep -q 'fitted d' cald.txt && [ -s cald/calibrations/c0001/field_curve.png ]"
# The nearest point of that grid is already below 0.95: the radius is reported as a bound, said to be one,
# and how to measure it; `catalog calibration` numbers the points from 1 as `calibrate` does.
"$bin" catalog calibration 1 --root cald > caldpts.txt
check "calibrate: a radius below the nearest point is a bound (< R px), flagged with how to measure it; no invented radius" \
  "jq -e '.field_similarity.radius_is_bound and (.field_similarity.radius_px == ([.field_similarity.curve[][0]] | min))' caldpts.json > /dev/null && grep -q 'field similarity: radius < ' cald.txt && grep -q 'Add points within' cald.txt && grep -q 'not scored' cald.txt"
check "catalog calibration: field line first, points numbered from 1 like calibrate's" \
  "head -2 caldpts.txt | grep -q 'radius < ' && grep -q '^point ' caldpts.txt && [ \"\$(awk '/^point /{getline; print \$1; exit}' caldpts.txt)\" = 1 ] && grep -q '^  point   1 ' cald.txt"
"$bin" calibrate --root cal --reanalyse 1 --max-radius 40 --json > calre.json 2> /dev/null
check "calibrate --reanalyse: a finished run analysed again from its frames with another crop" \
  "jq -e '.result.summary.scored == 4' calre.json > /dev/null && jq -e '.run.plan.max_radius == 40' cal/calibrations/c0001/similarity.json > /dev/null && [ \"\$(sqlite3 cal/catalog.sqlite \"SELECT count(*) FROM event WHERE kind='calibration_reanalysed'\")\" = 1 ]"
# Interrupted standalone run (killed after the 3rd committed frame): the same command resumes it.
FLARERIG_CRASH_AT=shot-committed:3 "$bin" calibrate --root calk --sim --grid 2x2 --brackets 1/10000,1/100,1 --settle-ms 0 > /dev/null 2>&1 && rc_kill=0 || rc_kill=$?
"$bin" calibrate --root calk --sim --grid 2x2 --brackets 1/10000,1/100,1 --settle-ms 0 > calk.txt 2> calk.err && rc=0 || rc=$?
check "calibrate: scores of every point and absolute paths when done, an ETA while shooting" \
  "[ \$(grep -Ec '^  point .*log-NCC (0\\.9|1\\.0)' calk.txt) -eq 4 ] && grep -q \"wrote $PWD/calk/calibrations/c0001/\" calk.txt && grep -q 'ETA' calk.err"
"$bin" catalog sessions --root calk --json > calsessions.json
"$bin" catalog stats --root calk --json > calstats.json
"$bin" catalog stats --root calk > calstats.txt
check "catalog stats: sessions as catalog sessions lists them, the calibration run counted apart" \
  "jq -e '.sessions == 0 and .calibration_runs == 1' calstats.json > /dev/null && grep -q '^sessions 0 ' calstats.txt && grep -q '^calibration runs 1' calstats.txt"
check "catalog sessions: a calibration run is not an operator session" "jq -e 'length == 0' calsessions.json > /dev/null && [ \"\$(sqlite3 calk/catalog.sqlite 'SELECT count(*) FROM session')\" = 1 ]"
check "calibrate: a killed standalone run resumes on the same command and finishes, 16 frames once each" \
  "[ $rc_kill -eq 137 ] && [ $rc -eq 0 ] && grep -q 'resuming calibration run 1' calk.err && [ \"\$(sqlite3 calk/catalog.sqlite 'SELECT count(*) || \"/\" || count(DISTINCT point_id || \":\" || exposure_idx) FROM calibration_frame')\" = 16/16 ] && grep -q '4 points scored' calk.txt"
# --points as a spreadsheet saves it: BOM, CRLF, quoted numbers, a blank trailing line.
printf '\357\273\277x_mm,y_mm\r\n20,20\r\n"120",20\r\n20,70\r\n120,"70"\r\n\r\n' > pts.csv
"$bin" calibrate --root calp --sim --points pts.csv --brackets 1/10000,1/100,1 --settle-ms 0 --json > calp.json 2> calp.err || cat calp.err
check "calibrate --points: a CRLF / BOM / quoted points file gives its 4 points" "jq -e '.state == \"done\" and .result.summary.scored == 4' calp.json > /dev/null"
printf 'x_mm,y_mm\r\n20,20\r\n30,abc\r\n' > badpts.csv
"$bin" calibrate --root calq --sim --points badpts.csv > /dev/null 2> calq.err && rc_pts=0 || rc_pts=$?
check "calibrate --points: a bad number is bad input with its line" "[ $rc_pts -eq 2 ] && grep -q 'badpts.csv line 3: y_mm must be a number' calq.err"
"$bin" calibrate --root calb --sim --grid 1x1 > /dev/null 2> calb.err && rc1=0 || rc1=$?
"$bin" calibrate --root calb --sim --brackets 1/100,fast > /dev/null 2> calb2.err && rc2=0 || rc2=$?
"$bin" --socket "$PWD/none.sock" calibrate --lens-state oil > /dev/null 2> calb3.err && rc3=0 || rc3=$?
check "calibrate: bad grid / bracket / no daemon are clear errors" \
  "[ $rc1 -eq 2 ] && grep -q 'NxM' calb.err && [ $rc2 -eq 2 ] && grep -q \"bad bracket time 'fast'\" calb2.err && [ $rc3 -ne 0 ] && grep -q 'standalone' calb3.err"

# ghosts analyze: a file (printed only), a catalogued pair (stored on its flare capture), bad input.
"$bin" ghosts analyze gt.png --json --overlay ghosts_ov.png > ghosts.json
check "ghosts analyze IMAGE: JSON with sources, a centre constraint and an overlay" \
  "jq -e '(.light_sources | length) > 0 and (.centre_constraint | IN(\"point\", \"line\", \"none\")) and .stored == false' ghosts.json >/dev/null && [ -s ghosts_ov.png ]"
"$bin" ghosts analyze --pair 1 --root ds --json > ghosts_pair.json
"$bin" catalog sql --root ds --json 'SELECT count(*) AS n FROM ghost_analysis WHERE pair_id = 1' > ghosts_rows.json
check "ghosts analyze --pair: stored on the pair's flare capture" \
  "jq -e '.stored == true and .mode == \"pair\"' ghosts_pair.json >/dev/null && jq -e '.[0].n == 1' ghosts_rows.json >/dev/null"
"$bin" ghosts analyze > /dev/null 2> ghosts_none.err && rc_g1=0 || rc_g1=$?
"$bin" ghosts analyze --pair 999 --root ds > /dev/null 2> ghosts_999.err && rc_g2=0 || rc_g2=$?
check "ghosts analyze: no input is exit 2, an unknown pair exit 3" "[ $rc_g1 -eq 2 ] && grep -q 'exactly one of' ghosts_none.err && [ $rc_g2 -eq 3 ]"

# reflect fuse: five sim views along a slider (the ghosts move against the scene), fused into view 2.
for i in 0 1 2 3 4; do
  "$bin" sim render --seed 3 --noise-seed $((40 + i)) --shift $(( (i - 2) * 45 )) $(( (i - 2) * 9 )) --ghost-decentre 26 -19 \
    --source-flux 60000 --out "view$i.png" > /dev/null
done
"$bin" reflect fuse --views view0.png view1.png view2.png view3.png view4.png --reference 2 --out fused.tiff --support support.png --json > fuse.json
check "reflect fuse: five views registered to the reference, the lens fitted, every pixel supported, the files written" \
  "jq -e '(.views | length) == 5 and .reference == 2 and (.lens.source | startswith(\"fitted\")) and (.lens.ratios | length) > 0 and .unsupported_fraction < 0.01 and ([.views[] | select(.index != 2) | .feature_inliers > 25] | all)' fuse.json >/dev/null && [ -s fused.tiff ] && [ -s support.png ]"
check "reflect fuse: view 3 is found 45 px right of the reference (the scene at -45, -9 in it)" \
  "jq -e '(.views[3].shift_px[0] + 45 | fabs) < 0.2 and (.views[3].shift_px[1] + 9 | fabs) < 0.2' fuse.json >/dev/null"
"$bin" ghosts analyze fused.tiff --json > fused_ghosts.json
check "reflect fuse: the fused float TIFF reads back as a linear frame" "jq -e '(.light_sources | length) > 0' fused_ghosts.json >/dev/null"
"$bin" reflect fuse --views view0.png view1.png view2.png view3.png view4.png --out fused_text.png > fuse.txt
check "reflect fuse: text report, the middle view by default" "grep -q 'into the reference view 2' fuse.txt && grep -q 'support:' fuse.txt && [ -s fused_text.png ]"
"$bin" reflect fuse --views view0.png view1.png --out x.tiff > /dev/null 2> fuse_two.err && rc_f1=0 || rc_f1=$?
"$bin" reflect fuse --views view0.png view1.png view2.png --reference 5 --out x.tiff > /dev/null 2> fuse_ref.err && rc_f2=0 || rc_f2=$?
"$bin" reflect fuse --views view0.png gt.png view2.png --out x.tiff > /dev/null 2> fuse_other.err && rc_f3=0 || rc_f3=$?
"$bin" reflect fuse --views view0.png view1.png view2.png --out x.jpg > /dev/null 2> fuse_ext.err && rc_f4=0 || rc_f4=$?
check "reflect fuse: two views, a reference out of range, a view of another scene, a bad --out: exit 2 with the reason, nothing written" \
  "[ $rc_f1 -eq 2 ] && grep -q 'at least 3 views' fuse_two.err && [ $rc_f2 -eq 2 ] && grep -q 'not one of the 3 views' fuse_ref.err && [ $rc_f3 -eq 2 ] && grep -q 'gt.png' fuse_other.err && [ $rc_f4 -eq 2 ] && grep -q '.tiff' fuse_ext.err && [ ! -e x.tiff ] && [ ! -e x.jpg ]"

# --catalog against --root: a typed --root conflicts; $FLARERIG_ROOT's default gives way (the URL is then checked).
rc_c1=0; "$bin" catalog stats --root "$PWD" --catalog postgresql://x@/y > cat_both.out 2> cat_both.err || rc_c1=$?
rc_c2=0; FLARERIG_ROOT="$PWD" "$bin" export --catalog notaurl --out shared_out > cat_env.out 2> cat_env.err || rc_c2=$?
check "--root with --catalog: a typed one is refused, \$FLARERIG_ROOT's default gives way" \
  "[ $rc_c1 -eq 2 ] && grep -q 'pick one' cat_both.err && [ $rc_c2 -eq 2 ] && grep -q 'postgresql:// URL' cat_env.err && ! grep -q 'pick one' cat_env.err"

# check-static's memory: the two frames' float luminance (4 B/px each, the PNG decoded row by row) and the
# check's working set, near 12 B/px in all; before the row-wise decode a 16-bit RGB PNG pair took 24 B/px.
"$bin" sim render --out mem_gt.png --seed 5 --size 4000x3000 > /dev/null
"$bin" sim render --out mem_fl.png --seed 5 --lens oil --size 4000x3000 > /dev/null
peak_kb=$(python3 -c 'import resource, subprocess, sys; subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL); print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)' "$bin" check-static mem_gt.png mem_fl.png)
echo "check-static 12 MP pair: peak RSS $((peak_kb / 1024)) MB"
check "check-static on a 12 MP 16-bit pair peaks under 18 MB per MP + 80 MB (was ${peak_kb} KB)" "[ $peak_kb -lt $((12 * 18 * 1024 + 80 * 1024)) ]"

echo "cli: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
