# Drives the real flarerigd --sim over its socket with the real flarerig (daemon_test.sh, lab_test.sh).
# Source it with FLARERIG_BIN_DIR set (the directory holding flarerig and flarerigd); it uses $daemon and
# $sock, and the caller's cleanup stops a daemon left running.
daemon=${daemon:-}
# start_daemon ROOT [extra flarerigd args...]; env FLARERIG_CRASH_AT passes through.
start_daemon() {
  local root=$1; shift
  mkdir -p "$root"
  sock="$root/${SOCK_NAME:-d.sock}"
  "$FLARERIG_BIN_DIR/flarerigd" --root "$root" --sim --sim-size "${SIM_SIZE:-384x256}" --socket "$sock" "$@" 2>> "$root/flarerigd.log" &
  daemon=$!
  for _ in $(seq 100); do [ -S "$sock" ] && return 0; kill -0 $daemon 2>/dev/null || return 1; sleep 0.05; done
  return 1
}
# Safe with no daemon running and under set -e (lab_test.sh calls it from its EXIT trap).
stop_daemon() { [ -n "$daemon" ] || return 0; kill "$daemon" 2>/dev/null || true; wait "$daemon" 2>/dev/null || true; daemon=; }
F() { "$FLARERIG_BIN_DIR/flarerig" --socket "$sock" "$@"; }
state() { F status --json 2>/dev/null | jq -r .state; }

# drive ROOT POLICY: answer every prompt until done/aborted or the daemon is gone. POLICY for a rejected
# shot: retake | regt-then-retake. Returns 0 when done, 1 when the daemon died, 2 on a stuck session.
drive() {
  local policy=${2:-retake} regt=0 kinds=(oil dust fingerprint scratch other) s st
  for _ in $(seq 600); do
    kill -0 "$daemon" 2>/dev/null || return 1
    s=$(F status --json 2>/dev/null) || { kill -0 "$daemon" 2>/dev/null || return 1; sleep 0.05; continue; }
    st=$(jq -r .state <<<"$s")
    case "$st" in
      done) return 0 ;;
      aborted|idle) return 2 ;;
      running) sleep 0.05 ;;
      suspended|paused) F resume > /dev/null 2>&1 ;;
      awaiting_operator)
        case $(jq -r .prompt.kind <<<"$s") in
          degrade) F confirm --degradation "${kinds[$(( $(jq -r .progress.degradation <<<"$s") - 1 ))]}" --note "it" > /dev/null 2>&1 ;;
          rejected|undetermined)
            if [ "$policy" = regt-then-retake ] && [ $regt -eq 0 ]; then regt=1; F regt > /dev/null 2>&1; else F retake > /dev/null 2>&1; fi ;;
          *) F confirm > /dev/null 2>&1 ;;
        esac ;;
    esac
  done
  return 2
}
