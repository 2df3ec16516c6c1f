#!/usr/bin/env bash
# Integration (#16.13): the daemon socket serves its owner only. The real flarerig run as another uid
# (nobody, via setpriv) against a real flarerigd --sim: refused with exit 3 ("cannot connect", as
# docs/daemon.md says) and a message that says why — through the 0600 mode, and after `chmod 777` by the
# daemon's SO_PEERCRED check; with --allow-group GROUP a member of GROUP is served and a non-member is not.
# Needs root (CI runs the tests as root); exits 77 (skipped) otherwise.
set -uo pipefail
bin="$1"
if [ "$(id -u)" -ne 0 ]; then echo "socket access: needs root to run flarerig as another uid; skipped"; exit 77; fi
probe_uid=65534  # nobody
group=flarerig-test-lab
getent group "$group" > /dev/null || groupadd --system "$group" || { echo "FAIL: groupadd $group"; exit 1; }
gid=$(getent group "$group" | cut -d: -f3)
work=$(mktemp -d)
chmod 0755 "$work"  # the other uid must reach the socket file; the socket's own mode and the daemon decide
daemon=
cleanup() { [ -n "$daemon" ] && kill "$daemon" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

sock=$work/root/d.sock
start_daemon() {
  mkdir -p "$work/root"
  "$bin/flarerigd" --root "$work/root" --sim --sim-size 384x256 --socket "$sock" "$@" 2>> "$work/flarerigd.log" &
  daemon=$!
  for _ in $(seq 100); do [ -S "$sock" ] && return 0; kill -0 $daemon 2>/dev/null || return 1; sleep 0.05; done
  return 1
}
stop_daemon() { kill "$daemon" 2>/dev/null; wait "$daemon" 2>/dev/null; daemon=; }
mkdir -p "$work/root" && chmod 0755 "$work/root"
# as_probe [--groups G] ARGS...: flarerig as uid nobody; stderr to $work/err, exit code in $rc.
as_probe() {
  local groups=(--clear-groups)
  if [ "$1" = --groups ]; then groups=(--groups "$2"); shift 2; fi
  setpriv --reuid "$probe_uid" --regid "$probe_uid" "${groups[@]}" -- "$bin/flarerig" --socket "$sock" "$@" > "$work/out" 2> "$work/err"
  rc=$?
}

as_probe status
check "no daemon: exit 3" "[ $rc -eq 3 ]"

start_daemon || { echo "FAIL: flarerigd did not start"; cat "$work/flarerigd.log"; exit 1; }
check "the socket is 0600" "[ \"\$(stat -c %a '$sock')\" = 600 ]"
"$bin/flarerig" --socket "$sock" status --json > "$work/own.json"
check "the owner is served" "jq -e '.state == \"idle\"' '$work/own.json' > /dev/null"

as_probe status
check "another uid through the 0600 mode: exit 3" "[ $rc -eq 3 ]"
check "... told the socket belongs to another user and about --allow-group" "grep -q 'belongs to another user' '$work/err' && grep -q -- '--allow-group' '$work/err'"

chmod 0777 "$sock"
as_probe status
check "another uid after chmod 777: exit 3 (refused by SO_PEERCRED)" "[ $rc -eq 3 ]"
check "... told it is refused and what to do" "grep -q 'uid $probe_uid is refused' '$work/err' && grep -q -- '--allow-group' '$work/err'"
as_probe session start --operator mallory --scenes 1
check "another uid cannot start a session" "[ $rc -eq 3 ] && [ \"\$(\"$bin/flarerig\" --socket '$sock' status --json | jq -r .state)\" = idle ]"
check "the daemon logs the refusal" "grep -q 'refused a connection from uid $probe_uid' '$work/flarerigd.log'"
check "the owner is still served" "\"$bin/flarerig\" --socket '$sock' status > /dev/null"
stop_daemon

start_daemon --allow-group "$group" || { echo "FAIL: flarerigd --allow-group did not start"; cat "$work/flarerigd.log"; exit 1; }
check "--allow-group: the socket is 0660 in the group" "[ \"\$(stat -c '%a %g' '$sock')\" = '660 $gid' ]"
as_probe --groups "$gid" status --json
check "--allow-group: a member is served" "[ $rc -eq 0 ] && jq -e '.state == \"idle\"' '$work/out' > /dev/null"
as_probe status
check "--allow-group: a non-member is not (exit 3)" "[ $rc -eq 3 ]"
chmod 0777 "$sock"
as_probe status
check "--allow-group: a non-member after chmod 777 is refused by the daemon" "[ $rc -eq 3 ] && grep -q 'is refused' '$work/err'"
stop_daemon

"$bin/flarerigd" --root "$work/root" --sim --socket "$sock" --allow-group no-such-group-flarerig 2> "$work/nogroup.err"
check "--allow-group with an unknown group: exit 2, named" "[ $? -eq 2 ] && grep -q \"no group named 'no-such-group-flarerig'\" '$work/nogroup.err'"

echo "socket access: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
