#!/usr/bin/env bash
# Integration: the real flarerigd --sim driven by the real flarerig over its socket — a full session,
# pause/resume, abort, retake and a new GT after a bump, suspend/resume on a disconnect, bad requests,
# and crash safety: SIGKILL at 12 points of a session (including between rename and commit), restart,
# finish, and every shot is in the catalogue exactly once with every file accounted for.
set -uo pipefail
bin="$1"
work=$(mktemp -d)
daemon=
cleanup() {
  [ -n "$daemon" ] && kill "$daemon" 2>/dev/null && wait "$daemon" 2>/dev/null
  mountpoint -q "$work/full-disk" 2>/dev/null && umount "$work/full-disk"
  rm -rf "$work"
}
trap cleanup EXIT
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

FLARERIG_BIN_DIR=$bin
# shellcheck source=../support/daemon_drive.sh
source "$(dirname "${BASH_SOURCE[0]}")/../support/daemon_drive.sh"
sql() { sqlite3 "$1/catalog.sqlite" "$2"; }

# Every file under sessions/ and fused/ is named by a row — a capture, or a reflective pair's fused view,
# support or report — and every row (but a capture marked 'missing') names a file that is there.
files_match_rows() {
  local root=$1 dirs=()
  for d in sessions fused; do [ -d "$root/$d" ] && dirs+=("$d"); done
  diff <(cd "$root" && find "${dirs[@]}" -type f | sort) \
       <(sql "$root" "SELECT path FROM capture WHERE status <> 'missing' UNION ALL SELECT fused_path FROM reflective_pair
                      UNION ALL SELECT support_path FROM reflective_pair UNION ALL SELECT report_path FROM reflective_pair" | sort) > /dev/null
}

# 1. A full session.
r=$work/full
start_daemon "$r"
check "status with no session: idle" "[ \"\$(state)\" = idle ]"
F session start --operator ana --scenes 2 --degradations 2 --shots 2 > "$work/start.txt"
check "start prints the first prompt" "grep -q 'wipe the lens protective glass' '$work/start.txt'"
F status --json > "$work/status.json"
check "status --json: state, prompt, position" "jq -e '.state == \"awaiting_operator\" and .prompt.kind == \"clean\" and .progress.scene == 1 and .progress.scenes == 2' '$work/status.json' > /dev/null"
drive "$r"; rc=$?
check "full session finishes" "[ $rc -eq 0 ]"
check "full: 2 GT, 8 flare, 8 accepted" "[ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='gt'\")/\$(sql $r \"SELECT count(*) FROM capture WHERE kind='flare'\")/\$(sql $r \"SELECT count(*) FROM pair WHERE verdict='accepted'\")\" = 2/8/8 ]"
check "full: session done" "[ \"\$(sql $r \"SELECT status FROM session\")\" = done ]"
check "full: files match rows" "files_match_rows $r"
F status > "$work/done.txt"
check "a finished session's status: the summary, the last shot and the next step" \
  "grep -q 'summary: 8 pair(s) accepted, 0 rejected' '$work/done.txt' && grep -q 'last  shot' '$work/done.txt' && grep -q 'next: flarerig export --root' '$work/done.txt'"
F session start --operator bo --scenes 1 > /dev/null 2>&1
check "a second session may start after the first is done" "[ \"\$(state)\" = awaiting_operator ]"
"$bin/flarerig" catalog stats --root "$r" --json > "$work/stats.json"
check "catalog stats --json: sessions, scenes, captures by kind, pairs" "jq -e '.sessions == 2 and .scenes == 2 and .captures.gt == 2 and .captures.flare == 8 and .pairs.accepted == 8 and .pairs.rejected == 0' '$work/stats.json' > /dev/null"
stop_daemon

# 2. Bad requests: error replies, the daemon keeps serving.
r=$work/bad
start_daemon "$r"
out=$(F rpc 'this is not json'); rc=$?
check "invalid JSON: error reply, exit 2" "[ $rc -eq 2 ] && jq -e '.ok == false and (.error.message | test(\"invalid JSON\"))' <<<'$out' > /dev/null"
out=$(F rpc '{"id":7,"method":"fly"}')
check "unknown method: error names the known ones" "jq -e '.id == 7 and .ok == false and (.error.message | test(\"unknown method\"))' <<<'$out' > /dev/null"
out=$(F rpc '{"id":8,"method":"abort","params":{"reason":42}}')
check "wrong parameter type: error" "jq -e '.ok == false and (.error.message | test(\"must be a string\"))' <<<'$out' > /dev/null"
out=$(F rpc '{"id":9,"method":"start","params":{"plan":{"operator":"x","scenes":0}}}')
check "invalid plan: error" "jq -e '.ok == false and (.error.message | test(\"scenes\"))' <<<'$out' > /dev/null"
out=$(F rpc "$(head -c 70000 /dev/zero | tr '\0' 'x')")
check "oversize line: error reply" "jq -e '.ok == false and (.error.message | test(\"64 KiB\"))' <<<'$out' > /dev/null"
check "the daemon still serves after all that" "[ \"\$(state)\" = idle ]"
F confirm 2> "$work/confirm.err"; rc=$?
check "confirm while idle: exit 2, clear message" "[ $rc -eq 2 ] && grep -q 'cannot confirm while the session is idle' '$work/confirm.err'"
F abort 2> /dev/null; rc=$?
check "abort with no session open: refused" "[ $rc -eq 2 ]"
stop_daemon
"$bin/flarerig" --socket "$work/nowhere.sock" status 2> "$work/nodaemon.err"; rc=$?
check "no daemon: exit 3 with a hint how to start it" "[ $rc -eq 3 ] && grep -q 'flarerigd --root' '$work/nodaemon.err'"

# 3. Pause (deferred and immediate) and resume; abort keeps the shots.
r=$work/pause
start_daemon "$r"
F session start --operator ana --scenes 1 --degradations 2 --shots 3 > /dev/null
F confirm > /dev/null; F confirm > /dev/null
for _ in $(seq 100); do [ "$(state)" = awaiting_operator ] && break; sleep 0.05; done
F confirm --degradation oil > /dev/null
F pause > /dev/null
for _ in $(seq 200); do [ "$(state)" = paused ] && break; sleep 0.05; done
check "deferred pause lands after the series of 3 shots" "[ \"\$(state)\" = paused ] && [ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='flare'\")\" = 3 ]"
F resume > /dev/null
check "resume returns to the DEGRADE prompt" "[ \"\$(F status --json | jq -r .prompt.kind)\" = degrade ]"
F pause --now > /dev/null
check "immediate pause while awaiting the operator" "[ \"\$(state)\" = paused ]"
F abort --reason "clouds" > /dev/null
check "abort: session aborted with its reason, shots kept" "[ \"\$(sql $r \"SELECT status || ':' || abort_reason FROM session\")\" = aborted:clouds ] && [ \"\$(sql $r 'SELECT count(*) FROM capture')\" = 4 ]"
stop_daemon

# 4. A bump: the shot is rejected; retake is still moved; a new GT fixes the rest of the scene.
r=$work/bump
start_daemon "$r" --sim-faults bump@3
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
drive "$r" regt-then-retake; rc=$?
check "bumped session finishes" "[ $rc -eq 0 ]"
check "bump: one rejected pair with the reason 'camera moved'" "[ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict='rejected' AND reason LIKE '%camera moved%'\")\" = 1 ]"
check "bump: a second GT was shot, 4 accepted pairs" "[ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='gt'\")\" = 2 ] && [ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict='accepted'\")\" = 4 ]"
check "bump: the rejected shot is kept as rejected" "[ \"\$(sql $r \"SELECT count(*) FROM capture WHERE status='rejected'\")\" = 1 ]"
stop_daemon

# 4b. The sim camera's world survives a restart (ROOT/.sim/camera.txt): SIGKILL after a bump and its regt
# (the new GT shot with the camera where the bump left it), restart — the bump neither fires again nor
# comes undone, so every shot after the regt pairs with the new GT.
r=$work/bump-restart
start_daemon "$r" --sim-faults bump@3
F session start --operator ana --scenes 1 --degradations 1 --shots 3 > /dev/null
F confirm > /dev/null; F confirm > /dev/null
for _ in $(seq 200); do [ "$(F status --json | jq -r .prompt.kind)" = degrade ] && break; sleep 0.05; done
F confirm --degradation oil > /dev/null
for _ in $(seq 400); do [ "$(F status --json | jq -r .prompt.kind)" = rejected ] && break; sleep 0.05; done
F regt > /dev/null; F confirm > /dev/null; F confirm > /dev/null
for _ in $(seq 200); do [ "$(F status --json | jq -r .prompt.kind)" = degrade ] && break; sleep 0.05; done
rejected_before=$(sql "$r" "SELECT count(*) FROM pair WHERE verdict = 'rejected'")
kill -9 "$daemon"; wait "$daemon" 2>/dev/null; daemon=
start_daemon "$r" --sim-faults bump@3
drive "$r"; rc=$?
check "sim restart: the bump fired once, the restart kept it: no rejection after the restart, 3 accepted pairs" \
  "[ $rc -eq 0 ] && [ $rejected_before -eq 1 ] && [ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict = 'rejected'\")\" = 1 ] && [ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict = 'accepted'\")\" = 3 ]"
check "sim restart: the camera's state file counts every capture and keeps the bumped pose" \
  "read -r magic v shots dx dy rot < $r/.sim/camera.txt && [ \$shots -eq \$(sql $r 'SELECT count(*) FROM capture') ] && [ \$dx = 2.5 ] && [ \$dy = -1.5 ]"
check "sim restart: the state file is not a stray file to verify" "'$bin/flarerig' catalog verify --root '$r' > /dev/null"
stop_daemon

# 5. A disconnect suspends; resume shoots the same step again.
r=$work/disc
start_daemon "$r" --sim-faults disconnect@3
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
F confirm > /dev/null; F confirm > /dev/null
for _ in $(seq 100); do [ "$(state)" = awaiting_operator ] && break; sleep 0.05; done
F confirm --degradation dust > /dev/null
for _ in $(seq 200); do [ "$(state)" = suspended ] && break; sleep 0.05; done
check "disconnect: suspended with the fault in the prompt" "F status --json | jq -e '.state == \"suspended\" and .prompt.kind == \"fault\" and (.fault | test(\"disconnected\"))' > /dev/null"
drive "$r"; rc=$?
check "disconnect: resumed and finished, 4 flare shots, no duplicate" "[ $rc -eq 0 ] && [ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='flare'\")\" = 4 ]"
stop_daemon

# 6. The interactive mode, answered from a pipe: Enter, Enter, a bad kind, kind + note, Enter (closing GT).
# The pause before the kind leaves the GT shot to happen while the question waits: its verdict must show
# right then, before the next answer. The socket is found as ROOT/flarerigd.sock without XDG_RUNTIME_DIR.
r=$work/run
SOCK_NAME=flarerigd.sock start_daemon "$r"
{ printf '\n\n'; sleep 3; printf 'mud\ndust\nthumb\n\n'; } |
  env -u XDG_RUNTIME_DIR -u FLARERIG_SOCKET timeout 120 "$bin/flarerig" session run --root "$r" --operator ana --scenes 1 --degradations 1 --shots 2 --closing-gt > "$work/run.txt" 2>&1; rc=$?
check "session run: finished from the prompts alone" "[ $rc -eq 0 ] && grep -q 'all 1 scene(s) done' '$work/run.txt'"
check "session run: every shot's verdict printed (GT, 2 flare, closing GT)" \
  "[ \$(grep -c '^  shot GT ' '$work/run.txt') -eq 1 ] && [ \$(grep -c '^  shot dust .*accepted' '$work/run.txt') -eq 2 ] && [ \$(grep -c '^  closing GT .*scene unchanged' '$work/run.txt') -eq 1 ]"
check "session run: the GT verdict shows while the kind question waits, not after the next answer" \
  "[ \$(grep -n '^  shot GT ' '$work/run.txt' | cut -d: -f1) -lt \$(grep -n 'note: ' '$work/run.txt' | head -1 | cut -d: -f1) ]"
check "session run: a bad degradation kind is refused right away and asked again" \
  "grep -q \"'mud' is not one of: oil, dust, fingerprint, scratch, other\" '$work/run.txt' && [ \$(grep -c 'note: ' '$work/run.txt') -eq 1 ]"
check "session run: no 'answer: flarerig ...' hints inside the interactive loop" "! grep -q 'answer: flarerig' '$work/run.txt'"
check "session run: degradation with its note, closing GT logged" "[ \"\$(sql $r \"SELECT kind || ':' || description FROM degradation\")\" = dust:thumb ] && [ \"\$(sql $r \"SELECT count(*) FROM event WHERE kind='closing_gt'\")\" = 1 ]"
# Answers that end early: the shots already under way are still printed, then it leaves at the prompt.
printf '\n\n' | env -u XDG_RUNTIME_DIR timeout 60 "$bin/flarerig" session run --operator bo --degradations 1 --shots 1 --root "$r" > "$work/run2.txt" 2>&1; rc=$?
check "session run: out of answers: GT verdict printed, leaves at the next prompt, session kept" \
  "[ $rc -eq 0 ] && grep -q '^  shot GT ' '$work/run2.txt' && grep -q 'leaving at this prompt' '$work/run2.txt' && [ \"\$(F status --json | jq -r .prompt.kind)\" = degrade ]"
check "status --socket after the subcommand" "[ \"\$(\"$bin/flarerig\" status --json --socket \"$sock\" | jq -r .state)\" = awaiting_operator ]"
F abort > /dev/null; rc=$?
check "abort without --reason (optional): the session ends aborted" "[ $rc -eq 0 ] && [ \"\$(sql $r 'SELECT status FROM session ORDER BY id DESC LIMIT 1')\" = aborted ]"
stop_daemon

# 6b. The prompts' defaults are their recommendations, answered from a pipe: a rejected shot's Enter is
# retake; after the same motion again ("a retake cannot pair with this GT") Enter is regt; after the regt,
# "apply the dust degradation 1 again" refuses oil (the pairs so far are dust) and takes Enter as dust.
# The summary counts the two rejections (2.9xx px, apart by noise) as one cause.
r=$work/defaults
start_daemon "$r" --sim-faults bump@2
{ printf '\n\ndust\nfirst smear\n'; printf '\n\n\n\n'; printf 'oil\nwrong\n\ndust again\n'; } |
  env -u XDG_RUNTIME_DIR timeout 120 "$bin/flarerig" --socket "$sock" session run --operator ana --scenes 1 --degradations 1 --shots 1 > "$work/defaults.txt" 2>&1; rc=$?
check "session run defaults: finished after the bump on Enters" "[ $rc -eq 0 ] && grep -q 'all 1 scene(s) done' '$work/defaults.txt'"
check "session run defaults: a first rejection offers [retake], the same motion again [regt]" \
  "grep -q 'retake, skip or regt \[retake\]: ' '$work/defaults.txt' && grep -q 'regt, skip or retake \[regt\]: ' '$work/defaults.txt'"
check "session run defaults: Enter answered retake, then regt (2 GTs; 1 retake, 1 regt logged)" \
  "[ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='gt'\")/\$(sql $r \"SELECT count(*) FROM event WHERE kind='retake'\")/\$(sql $r \"SELECT count(*) FROM event WHERE kind='regt'\")\" = 2/1/1 ]"
check "session run defaults: the re-applied degradation offers [dust], refuses oil with the reason, Enter keeps dust" \
  "grep -q 'degradation kind (oil, dust, fingerprint, scratch, other) \[dust\]: ' '$work/defaults.txt' && grep -q 'degradation 1 is dust: apply the dust again' '$work/defaults.txt' && [ \"\$(sql $r \"SELECT group_concat(kind) FROM degradation\")\" = dust ] && [ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict='accepted'\")\" = 1 ]"
check "the summary groups the two rejections by cause, not by their decimals" "grep -q '^  rejected 2x: camera moved\$' '$work/defaults.txt'"
acc=$(sql "$r" "SELECT id FROM pair WHERE verdict = 'accepted'")
"$bin/flarerig" catalog show --root "$r" --pair "$acc" --json > "$work/defaults-show.json"
"$bin/flarerig" catalog show --root "$r" --pair 1 --json > "$work/defaults-show1.json"
check "catalog show --pair: the re-applied degradation's pair has its own note, the first smear's pairs theirs" \
  "jq -e '.degradation_note == \"dust again\" and .degradation_first_note == \"first smear\"' '$work/defaults-show.json' > /dev/null && jq -e '.degradation_note == \"first smear\"' '$work/defaults-show1.json' > /dev/null"
stop_daemon

# 6c. Ctrl-C in session run leaves the loop, not the session: it says the session goes on in flarerigd
# and how to pause, abort or attach again; exit 130; the daemon still has the session.
r=$work/ctrlc
start_daemon "$r"
{ printf '\n\n'; sleep 8; } |
  env -u XDG_RUNTIME_DIR timeout --preserve-status -s INT 4 "$bin/flarerig" --socket "$sock" session run --operator ana --scenes 1 --degradations 1 --shots 2 > "$work/ctrlc.txt" 2>&1; rc=$?
check "session run Ctrl-C: exit 130, the session goes on in flarerigd, pause / abort / attach named with the socket" \
  "[ $rc -eq 130 ] && grep -q 'the session goes on in flarerigd' '$work/ctrlc.txt' && grep -q -- \"flarerig --socket $sock pause\" '$work/ctrlc.txt' && grep -q -- 'abort --reason R' '$work/ctrlc.txt' && grep -q -- 'session run --attach' '$work/ctrlc.txt'"
check "session run Ctrl-C: the daemon kept the session (at the degrade prompt, GT shot)" \
  "[ \"\$(F status --json | jq -r .prompt.kind)\" = degrade ] && [ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind='gt'\")\" = 1 ]"
stop_daemon

# 7. Crash safety: SIGKILL at 12 points, restart, finish, count.
planned=4  # 1 scene x 2 degradations x 2 shots
for point in shot-downloaded:1 shot-downloaded:3 shot-linked:1 shot-linked:2 shot-linked:4 shot-hashed:3 \
             shot-in-transaction:1 shot-in-transaction:3 shot-in-transaction:5 shot-committed:1 shot-committed:2 shot-committed:4; do
  r=$work/crash-${point/:/-}
  FLARERIG_CRASH_AT=$point start_daemon "$r"
  F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
  drive "$r"; rc=$?
  wait "$daemon" 2>/dev/null; code=$?; daemon=
  ok_kill=$([ $rc -eq 1 ] && [ $code -eq 137 ] && echo yes || echo no)
  start_daemon "$r"
  drive "$r"; rc2=$?
  stop_daemon
  dup=$(sql "$r" "SELECT count(*) FROM (SELECT degradation_id, seq FROM capture WHERE kind='flare' AND status='ok' GROUP BY 1, 2 HAVING count(*) > 1)")
  got=$(sql "$r" "SELECT count(*) FROM capture WHERE kind='flare' AND status='ok'")
  gts=$(sql "$r" "SELECT count(*) FROM capture WHERE kind='gt'")
  integrity=$(sql "$r" "PRAGMA integrity_check")
  check "crash at $point: killed, restarted, finished; $planned flare shots once each, 1 GT, files match, integrity ok" \
    "[ $ok_kill = yes ] && [ $rc2 -eq 0 ] && [ $dup = 0 ] && [ $got = $planned ] && [ $gts = 1 ] && files_match_rows $r && [ $integrity = ok ]"
done
# A kill between rename and commit leaves a file without a row: it must be quarantined, not lost or reused.
r=$work/crash-shot-linked-2
check "crash after rename: the orphan file is in quarantine/ and logged" \
  "[ \$(find $r/quarantine -type f | wc -l) -eq 1 ] && [ \"\$(sql $r \"SELECT count(*) FROM event WHERE kind='quarantined'\")\" = 1 ]"

# 8. Calibration runs on the daemon: same engine rules, same catalogue, same crash safety.
cal_frames_match() {  # every file under calibrations/*/frames has a row, every ok row its file
  [ "$(find "$1/calibrations" -path '*/frames/*' -type f | wc -l)" -eq "$(sql "$1" "SELECT count(*) FROM capture WHERE kind IN ('psf','dark') AND status <> 'missing'")" ]
}
calstate() { F status --json 2>/dev/null | jq -r '.calibration.state // "none"'; }
wait_cal() {  # wait_cal STATE...: until the calibration run is in one of the states (or the daemon died)
  for _ in $(seq 1200); do
    kill -0 "$daemon" 2>/dev/null || return 1
    case " $* " in *" $(calstate) "*) return 0 ;; esac
    sleep 0.05
  done
  return 2
}
CAL=(--lens-state oil --grid 2x2 --brackets 1/10000,1/100,1 --settle-ms 0)
r=$work/cal
SIM_SIZE=640x427 start_daemon "$r"
timeout 300 "$bin/flarerig" --socket "$sock" calibrate "${CAL[@]}" --json > "$work/cal.json" 2> "$work/cal.err"; rc=$?
check "calibrate on flarerigd: done, 4 points scored, similarity holds for one oil pupil" \
  "[ $rc -eq 0 ] && jq -e '.state == \"done\" and .result.summary.scored == 4 and .result.summary.min_log_ncc > 0.98' '$work/cal.json' > /dev/null"
check "calibrate: a progress line on stderr" "grep -q 'point 2/4' '$work/cal.err'"
check "calibrate: run, 4 points with metrics, 16 frames linked (4 dark + 12 psf), homography stored" \
  "[ \"\$(sql $r \"SELECT state || '/' || (SELECT count(*) FROM calibration_point WHERE log_ncc IS NOT NULL) || '/' || (SELECT count(*) FROM calibration_frame) || '/' || (SELECT count(*) FROM capture WHERE kind='dark') || '/' || (homography_json IS NOT NULL) FROM calibration_run\")\" = done/4/16/4/1 ]"
check "calibrate: similarity.json, heatmap and contact sheet in the run folder" \
  "jq -e '.points | length == 4' $r/calibrations/c0001/similarity.json > /dev/null && [ -s $r/calibrations/c0001/heatmap.png ] && [ -s $r/calibrations/c0001/contact_sheet.png ]"
"$bin/flarerig" catalog calibrations --root "$r" --json > "$work/cals.json"
check "catalog calibrations: the run is queryable" "jq -e '.[0].lens_state == \"oil\" and .[0].points == 4 and .[0].frames == 16 and .[0].min_log_ncc > 0.98' '$work/cals.json' > /dev/null"
F calibrate --lens-state oil --grid 3x2 --brackets 1/10000,1/100,1 --settle-ms 300 --detach > /dev/null
check "during a calibration run a capture session is refused" "! F session start --operator ana > /dev/null 2>&1"
F pause --now > /dev/null
check "pause --now: the run pauses, status says calibration" "wait_cal paused && [ \"\$(F status --json | jq -r .mode)\" = calibration ]"
n1=$(sql "$r" "SELECT count(*) FROM calibration_frame")
sleep 1
check "a paused run shoots nothing" "[ \"\$(sql $r 'SELECT count(*) FROM calibration_frame')\" = $n1 ]"
F resume > /dev/null
F abort --reason "wrong LED" > /dev/null
check "abort: the run and its session end with the reason" \
  "wait_cal aborted && [ \"\$(sql $r \"SELECT c.state || ':' || s.abort_reason FROM calibration_run c JOIN session s ON s.id = c.session_id WHERE c.id = 2\")\" = 'aborted:wrong LED' ]"
stop_daemon
# A camera that drops off the bus mid-run: the run suspends with the fault, resume re-opens, re-homes,
# moves back and shoots the same frame; nothing is lost or doubled.
r=$work/calfault
SIM_SIZE=640x427 start_daemon "$r" --sim-faults disconnect@6
F calibrate "${CAL[@]}" --json > "$work/calfault.json" 2> /dev/null; rc=$?
check "calibration fault: the run suspends with the fault (exit 4)" \
  "[ $rc -eq 4 ] && jq -e '.state == \"suspended\" and (.fault | test(\"disconnected\"))' '$work/calfault.json' > /dev/null"
F resume > /dev/null
check "calibration fault: resumed, finished, 16 frames once each" \
  "wait_cal done && [ \"\$(sql $r 'SELECT count(*) || \"/\" || count(DISTINCT point_id || \":\" || exposure_idx) FROM calibration_frame')\" = 16/16 ] && [ \"\$(sql $r \"SELECT count(*) FROM event WHERE kind='suspended'\")\" = 1 ]"
stop_daemon
for point in shot-in-transaction:6 shot-linked:3; do
  r=$work/calcrash-${point/:/-}
  FLARERIG_CRASH_AT=$point SIM_SIZE=640x427 start_daemon "$r"
  F calibrate "${CAL[@]}" --detach > /dev/null
  wait_cal done; rc=$?
  wait "$daemon" 2>/dev/null; code=$?; daemon=
  SIM_SIZE=640x427 start_daemon "$r"
  wait_cal done; rc2=$?
  dup=$(sql "$r" "SELECT count(*) FROM (SELECT point_id, exposure_idx FROM calibration_frame GROUP BY 1, 2 HAVING count(*) > 1)")
  check "calibration crash at $point: killed, resumed by the restart, 16 frames once each, files match, analysed" \
    "[ $rc -eq 1 ] && [ $code -eq 137 ] && [ $rc2 -eq 0 ] && [ $dup = 0 ] && [ \"\$(sql $r 'SELECT count(*) FROM calibration_frame')\" = 16 ] && cal_frames_match $r && [ -s $r/calibrations/c0001/similarity.json ] && [ \"\$(sql $r \"SELECT count(*) FROM event WHERE kind='calibration_restored'\")\" = 1 ]"
  stop_daemon
done

# The wall clock steps back a day in the middle of a session (an NTP step, an RTC reset): libfaketime
# (Debian's faketime) moves CLOCK_REALTIME only, as NTP does. Every timeout and deadline is monotonic, so
# the session goes on as if nothing happened; captured_at shows the step, and order stays the row id.
libfaketime=/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1
r=$work/clockjump
echo "+0" > "$work/faketime"
LD_PRELOAD=$libfaketime FAKETIME_TIMESTAMP_FILE=$work/faketime FAKETIME_NO_CACHE=1 DONT_FAKE_MONOTONIC=1 start_daemon "$r"
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
(drive "$r"; echo $? > "$work/clockjump.rc") &
driver=$!
for _ in $(seq 400); do [ "$(sql "$r" "SELECT count(*) FROM capture WHERE kind = 'flare'" 2>/dev/null)" -ge 1 ] 2>/dev/null && break; sleep 0.05; done
echo "-1d" > "$work/faketime"
wait "$driver"
check "clock jump: the wall clock stepped back a day mid-session and the session finished, every shot paired once" \
  "[ \"\$(cat $work/clockjump.rc)\" = 0 ] && [ \"\$(sql $r \"SELECT count(*) FROM pair WHERE verdict = 'accepted'\")\" = 4 ] && [ \"\$(sql $r \"SELECT count(*) FROM capture\")\" = 5 ] && files_match_rows $r"
check "clock jump: captured_at shows the step (a later shot dated a day before the GT), the row order is the shooting order" \
  "[ \"\$(sql $r \"SELECT count(*) FROM capture f, capture g WHERE g.kind = 'gt' AND f.id > g.id AND julianday(g.captured_at) - julianday(f.captured_at) > 0.9\")\" -ge 1 ]"
stop_daemon

# The disk fills up on a real (tmpfs) filesystem: the shot that cannot be written suspends the session and
# leaves no .part behind; clients are served meanwhile; a resume on the still-full disk suspends again; a
# SIGTERM + restart keeps the session suspended with its reason and moves nothing into quarantine/; once
# there is room, resume finishes with every shot catalogued once. Needs root (mount); skipped otherwise.
full=$work/full-disk
mkdir -p "$full"
if [ "$(id -u)" -eq 0 ] && mount -t tmpfs -o size=6m tmpfs "$full" 2>/dev/null; then
  r=$full/root
  start_daemon "$r"
  F session start --operator ana --scenes 1 --degradations 1 --shots 3 > /dev/null
  F confirm > /dev/null; F confirm > /dev/null  # cleaned; positioned: the GT is shot
  for _ in $(seq 200); do [ "$(F status --json 2>/dev/null | jq -r .prompt.kind)" = degrade ] && break; sleep 0.05; done
  avail=$(df -k --output=avail "$full" | tail -1)
  dd if=/dev/zero of="$full/filler" bs=4k count=$(( (avail - 100) / 4 )) 2>/dev/null  # 100 KB left: less than a frame
  F confirm --degradation oil > /dev/null
  for _ in $(seq 200); do [ "$(state)" = suspended ] && break; sleep 0.05; done
  F status --json > "$work/full.json"
  check "disk full: the shot that cannot be written suspends the session, saying so" \
    "jq -e '.state == \"suspended\" and (.fault | test(\"disk full\"))' '$work/full.json' > /dev/null"
  check "disk full: no .part is left in the dataset" "[ -z \"\$(find $r -name '*.part')\" ]"
  F ping -n 50 --json > "$work/full-ping.json"
  check "disk full: clients are served while suspended (50 pings and statuses, each under 250 ms)" \
    "jq -e '.state == \"suspended\" and .ping.max_ms < 250 and .status.max_ms < 250' '$work/full-ping.json' > /dev/null"
  F resume > /dev/null
  for _ in $(seq 200); do [ "$(state)" = suspended ] && break; sleep 0.05; done
  check "disk full: a resume on the still-full disk suspends again, no .part left" \
    "[ \"\$(state)\" = suspended ] && [ -z \"\$(find $r -name '*.part')\" ]"
  stop_daemon
  start_daemon "$r"
  F status --json > "$work/full-restart.json"
  check "disk full: after SIGTERM + restart the session is still suspended with its reason; nothing went to quarantine/" \
    "jq -e '.state == \"suspended\" and (.fault | test(\"disk full\"))' '$work/full-restart.json' > /dev/null && [ -z \"\$(find $r -name '*.part')\" ] && [ -z \"\$(find $r/quarantine -type f 2>/dev/null)\" ]"
  rm -f "$full/filler"
  drive "$r"; rc=$?
  check "disk full: with room again the session finishes, every shot catalogued once, verify ok" \
    "[ $rc -eq 0 ] && [ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind = 'flare'\")/\$(sql $r \"SELECT count(*) FROM pair WHERE verdict = 'accepted'\")\" = 3/3 ] && files_match_rows $r && '$bin/flarerig' catalog verify --root '$r' > /dev/null"
  stop_daemon
  umount "$full"
else
  echo "SKIP: disk full (needs root to mount a small tmpfs)"
fi

# 9. A multi-view sequence on the sim slider (issue #15): every view shot, its ghosts analysed, the
# sequence catalogued; fewer than 3 views refused with the reason.
r=$work/multiview
start_daemon "$r" || echo "FAIL: daemon did not start"
F session start --kind multiview --operator ana --views 2 > "$work/mv2.out" 2> "$work/mv2.err"; rc=$?
check "multiview: 2 views refused with the reason" "[ $rc -ne 0 ] && grep -q 'at least 3 views' '$work/mv2.err' '$work/mv2.out'"
F session start --kind multiview --operator ana --views 4 --slider sim --step-mm 40 > /dev/null
check "multiview: the first prompt asks to frame the scene" "[ \"\$(F status --json | jq -r .prompt.kind)\" = position ]"
drive "$r"; rc=$?
check "multiview --slider sim: done, 4 views accepted at 0/40/80/120 mm, each with its ghost analysis, every file with its row" \
  "[ $rc = 0 ] && [ \"\$(sql $r \"SELECT group_concat(slider_mm, ',') FROM (SELECT slider_mm FROM view_capture WHERE accepted = 1 ORDER BY view_idx)\")\" = '0.0,40.0,80.0,120.0' ] && [ \"\$(sql $r \"SELECT count(*) FROM ghost_analysis\")\" = 4 ] && [ \"\$(sql $r \"SELECT count(*) FROM capture WHERE kind = 'view'\")\" = 4 ] && files_match_rows $r"
"$bin/flarerig" reflect list --root "$r" > "$work/rpl0.txt"
check "reflect list with no pairs yet: the sequence that can be fused, with its views" \
  "grep -q '0 reflective pair(s)' '$work/rpl0.txt' && grep -q 'sequences that can be fused' '$work/rpl0.txt' && grep -q '  sequence 1: 4 of 4 views accepted, 0 fused' '$work/rpl0.txt'"
# The sequence's ghost-free ground truth, catalogued as a reflective pair (the daemon still running).
"$bin/flarerig" reflect fuse --sequence 1 --root "$r" --json > "$work/rp.json" 2> "$work/rp.err"; rc=$?
check "reflect fuse --sequence: the middle view's fused GT catalogued, its sha256 the file's, every file with its row" \
  "[ $rc = 0 ] && jq -e '.id == 1 and .view_idx == 2 and .views_fused == 4 and .fused_path == \"fused/sequence-0001/fused-02.tiff\"' '$work/rp.json' > /dev/null && [ \"\$(sql $r \"SELECT fused_sha256 FROM reflective_pair WHERE id = 1\")\" = \"\$(sha256sum $r/fused/sequence-0001/fused-02.tiff | cut -d' ' -f1)\" ] && [ \"\$(sql $r \"SELECT support_sha256 FROM reflective_pair WHERE id = 1\")\" = \"\$(sha256sum $r/fused/sequence-0001/support-02.png | cut -d' ' -f1)\" ] && files_match_rows $r"
"$bin/flarerig" reflect fuse --sequence 1 --root "$r" > /dev/null 2> "$work/rp2.err"; rc=$?
check "reflect fuse --sequence again: exit 2, refused, nothing replaced" \
  "[ $rc = 2 ] && grep -q 'view 3 of sequence 1 is already fused: reflective pair 1' '$work/rp2.err' && [ \"\$(sql $r 'SELECT count(*) FROM reflective_pair')\" = 1 ] && [ \"\$(sql $r \"SELECT fused_sha256 FROM reflective_pair\")\" = \"\$(sha256sum $r/fused/sequence-0001/fused-02.tiff | cut -d' ' -f1)\" ]"
"$bin/flarerig" reflect fuse --sequence 1 --root "$r" --reference 2 > "$work/rp3.txt" 2>&1; rc=$?
check "reflect fuse --sequence --reference 2: view 2 as in view-02-t1.png, said so in the text" \
  "[ $rc = 0 ] && grep -q 'into view 2 of sequence 1 (view-02-' '$work/rp3.txt' && grep -q 'sequence 1, view 2 (capture' '$work/rp3.txt'"
"$bin/flarerig" reflect fuse --sequence 1 --root "$r" --reference 0 > /dev/null 2> "$work/rp4.err"; rc=$?
check "reflect fuse --sequence --reference 0: exit 2, views count from 1" "[ $rc = 2 ] && grep -q 'a view number, from 1' '$work/rp4.err'"
"$bin/flarerig" reflect list --root "$r" --json > "$work/rpl.json"
check "reflect list --json: the pairs with their reference views" \
  "jq -e 'length == 2 and .[0].id == 1 and (.[0].reference_path | test(\"view-03\")) and (.[1].reference_path | test(\"view-02\"))' '$work/rpl.json' > /dev/null"
"$bin/flarerig" catalog verify --root "$r" > "$work/rpv.out" 2>&1; rc=$?
check "catalog verify: the fused files are re-hashed, nothing altered or orphaned" "[ $rc = 0 ]"
printf x >> "$r/fused/sequence-0001/support-02.png"; touch "$r/fused/sequence-0001/stray.tiff"
"$bin/flarerig" catalog verify --root "$r" --json > "$work/rpv.json" 2>&1; rc=$?
check "catalog verify: an altered support image and a stray file under fused/ are named (exit 5)" \
  "[ $rc = 5 ] && jq -e '(.altered | index(\"fused/sequence-0001/support-02.png\")) != null and (.orphans | index(\"fused/sequence-0001/stray.tiff\")) != null' '$work/rpv.json' > /dev/null"
stop_daemon

echo "daemon: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
