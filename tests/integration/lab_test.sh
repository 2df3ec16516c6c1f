#!/usr/bin/env bash
# Integration: the lab's shared catalogue on a real PostgreSQL (tests/support/pg_server.sh). Four sim rigs
# (flarerig demo at 512x384: at 480x320 and below the static check finds too few textured tiles to measure
# a shift, so every pair is undetermined) sync into it at once while a reader queries; a repeated sync
# writes nothing; a sync against a crashed server fails with exit 4 and the next one, after the restart,
# completes; --files copies and verifies; `catalog pairs` / `catalog stats` / `export` with --catalog
# answer as with --root, for one rig or all. Then rigs that keep their catalogue on the server (demo and
# flarerigd with --catalog): four at once, and a daemon killed mid-shot. KEEP=1 keeps the work directory.
set -euo pipefail
bin="$1"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=../support/pg_server.sh
source "$here/../support/pg_server.sh"
work=$(mktemp -d)
chmod 755 "$work"
trap 'pg_server_stop; [ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
cd "$work"
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; failed=$((failed+1)); fi; }

pg_server_start "$work/pg"
url="$PG_URL"

for i in 1 2 3 4; do
  "$bin" demo --root "rig$i" --size 512x384 --seed "$i" --json > "demo$i.json" &
done
wait
local_pairs=0
for i in 1 2 3 4; do
  "$bin" catalog pairs --root "rig$i" --verdict all --json > "local$i.json"
  local_pairs=$((local_pairs + $(jq length "local$i.json")))
done
check "the four rigs have pairs" "[ $local_pairs -gt 4 ]"

"$bin" catalog sync --root rig1 --to "$url" --json > first.json 2> first.err  # creates the schema
# while_reading COUNTS CMD...: runs CMD i for i = 1..4 at once while a reader polls every rig's pairs on
# the server, appending each count to COUNTS; sets rcs to the number of runs that failed.
while_reading() {
  local counts=$1; shift
  rm -f "$counts.done"
  ( while [ ! -f "$counts.done" ]; do
      "$bin" catalog pairs --catalog "$url" --verdict all --json > "$counts.json" && jq length "$counts.json" >> "$counts"
    done ) &
  local reader=$! pids=() i p
  for i in 1 2 3 4; do "$@" "$i" & pids+=($!); done
  rcs=0
  for p in "${pids[@]}"; do wait "$p" || rcs=$((rcs + 1)); done
  touch "$counts.done"
  wait "$reader"
}
# Four syncs at once (one row per transaction, so they interleave) while a reader polls every rig's pairs.
sync_rig() { "$bin" catalog sync --root "rig$1" --to "$url" --batch 1 --json > "sync$1.json" 2> "sync$1.err"; }
while_reading reads.txt sync_rig
check "four concurrent syncs exit 0" "[ $rcs -eq 0 ]"
check "sync prints progress on stderr" "grep -q '^sync: capture ' sync2.err"
check "the reader ran" "[ \$(wc -l < reads.txt) -ge 1 ]"
check "the reader never saw pairs vanish" "sort -n -c reads.txt"
"$bin" catalog pairs --catalog "$url" --verdict all --json > all.json
check "every rig's pairs, none lost or duplicated" "[ \$(jq length all.json) -eq $local_pairs ] && [ \$(jq '[.[] | [.rig_uid, .pair_id]] | unique | length' all.json) -eq $local_pairs ]"
check "every pair's files resolve under its rig's root with the catalogued hash" \
  "jq -r '.[] | \"\(.gt_sha256)  \(.rig_root)/\(.gt_path)\n\(.flare_sha256)  \(.rig_root)/\(.flare_path)\"' all.json | sha256sum -c --quiet -"
check "rig 1 was already complete: the concurrent run wrote nothing" "jq -e '.rows_written == 0' sync1.json >/dev/null"
check "a new rig's sync wrote its captures" "jq -e '.captures_written > 0 and .tables.pair.written > 0' sync3.json >/dev/null"
"$bin" catalog sync --root rig3 --to "$url" --json > again.json 2>/dev/null
check "sync twice: nothing written the second time" "jq -e '.rows_written == 0 and .rows_sent > 0' again.json >/dev/null"

uid2=$(jq -r .rig_uid sync2.json)
"$bin" catalog pairs --catalog "$url" --rig "$uid2" --verdict all --json > rig2_shared.json
check "--rig: the same pairs as the rig's own catalogue" \
  "[ \"\$(jq -c '[.[] | [.pair_id, .flare_path, .verdict]]' rig2_shared.json)\" = \"\$(jq -c '[.[] | [.pair_id, .flare_path, .verdict]]' local2.json)\" ]"
"$bin" catalog pairs --catalog "$url" --degradation oil --min-sources 1 --since 2000-01-01 --json > oil.json
"$bin" catalog pairs --root rig4 --degradation oil --min-sources 1 --since 2000-01-01 --json > oil4.json
check "filters on the shared catalogue (oil, >= 1 source, since)" \
  "[ \$(jq length oil.json) -gt 0 ] && jq -e 'all(.[]; .degradation == \"oil\" and .light_sources >= 1 and .verdict == \"accepted\")' oil.json >/dev/null"
check "one rig's share of a filtered query equals its local answer" \
  "[ \$(jq --arg r \"\$(jq -r .rig_uid sync4.json)\" '[.[] | select(.rig_uid == \$r)] | length' oil.json) -eq \$(jq length oil4.json) ]"
"$bin" catalog pairs --catalog "$url" --limit 3 > compact.txt
check "the terminal table names the rig" "head -1 compact.txt | grep -q rig_host"

# catalog stats --catalog: each rig's counts as its own `catalog stats --root` gives them, and their sum.
"$bin" catalog stats --catalog "$url" --json > stats.json
stats_ok=1
for i in 1 2 3 4; do
  "$bin" catalog stats --root "rig$i" --json > "stats$i.json"
  keys='{sessions, scenes, degradations, captures, pairs, pairs_by_degradation, bytes}'
  [ "$(jq -c --arg r "/rig$i" ".rigs[] | select(.root | endswith(\$r)) | $keys" stats.json)" = "$(jq -c "$keys" "stats$i.json")" ] || stats_ok=0
done
check "catalog stats --catalog: four rigs, each equal to its own catalog stats --root" "[ $stats_ok = 1 ] && [ \$(jq '.rigs | length' stats.json) -eq 4 ]"
check "catalog stats --catalog: the total is the sum over the rigs" \
  "jq -e '.total.pairs.accepted == ([.rigs[].pairs.accepted] | add) and .total.bytes == ([.rigs[].bytes] | add) and .total.captures.flare == ([.rigs[].captures.flare] | add)' stats.json >/dev/null"
"$bin" catalog stats --catalog "$url" --rig "$uid2" --json > stats_rig2.json
check "catalog stats --rig: one rig" "[ \$(jq '.rigs | length' stats_rig2.json) -eq 1 ] && [ \$(jq -r '.rigs[0].rig_uid' stats_rig2.json) = $uid2 ]"
rc_stats=0; "$bin" catalog stats --catalog "$url" --rig no-such-rig > nostats.out 2> nostats.err || rc_stats=$?
check "catalog stats --rig unknown: exit 3, naming the rigs there are" "[ $rc_stats -eq 3 ] && grep -q 'its rigs' nostats.err"
"$bin" catalog stats --catalog "$url" > stats.txt
check "catalog stats --catalog in the terminal: a block per rig and the total" "[ \$(grep -c '^rig ' stats.txt) -eq 4 ] && grep -q '^total over 4 rig(s)' stats.txt"

"$bin" catalog sync --root rig2 --to "$url" --files store --json > files.json 2>/dev/null
"$bin" catalog captures --root rig2 --json > captures2.json
check "--files copies every capture" "[ \$(jq .files.copied files.json) -eq \$(jq length captures2.json) ]"
check "the copies carry the catalogued hashes" \
  "jq -r --arg d \"store/$uid2\" '.[] | \"\(.flare_sha256)  \(\$d)/\(.flare_path)\"' rig2_shared.json | sha256sum -c --quiet -"
"$bin" catalog sync --root rig2 --to "$url" --files store --json > files2.json 2>/dev/null
check "--files again: nothing copied twice" "jq -e '.files.copied == 0 and .files.present > 0' files2.json >/dev/null"

# export --catalog: every rig's accepted pairs into one training set (names prefixed by the rig), from the
# rigs' roots; from the --files store for one rig; a file altered in the store stops it (exit 2).
"$bin" export --catalog "$url" --out shared_export --json > export_all.json
check "export --catalog: every rig's accepted pairs, one name each" \
  "[ \$(jq .pairs export_all.json) -eq \$(jq '[.[] | select(.verdict == \"accepted\")] | length' all.json) ] && [ \$(ls shared_export/input | wc -l) -eq \$(jq .pairs export_all.json) ] && [ \$(jq '.source_rigs | length' shared_export/manifest.json) -eq 4 ]"
"$bin" export --catalog "$url" --rig "$uid2" --files store --out store_export --format png16 --json > export_store.json  # png16: the files as they are
check "export --catalog --rig --files: rig 2's accepted pairs from the store, its GTs byte for byte" \
  "[ \$(jq .pairs export_store.json) -eq \$(jq '[.[] | select(.verdict == \"accepted\")] | length' rig2_shared.json) ] && cmp -s store_export/gt/\$(ls store_export/gt | head -1) store/$uid2/\$(jq -r '[.[] | select(.verdict == \"accepted\")][0].gt_path' rig2_shared.json)"
gt_rel=$(jq -r '[.[] | select(.verdict == "accepted")][0].gt_path' rig2_shared.json)
echo tampered >> "store/$uid2/$gt_rel"
rc_export=0; "$bin" export --catalog "$url" --rig "$uid2" --files store --out store_export2 > export_bad.out 2> export_bad.err || rc_export=$?
check "export --catalog: a file changed in the store stops the export (exit 2, the file named)" \
  "[ $rc_export -eq 2 ] && grep -q 'changed after its sync' export_bad.err && grep -qF '$gt_rel' export_bad.err"

# A cut connection: the server crashes; the sync says how to finish; after the restart it finishes.
"$bin" demo --root rig5 --size 512x384 --seed 5 >/dev/null
pg_server_crash
set +e
"$bin" catalog sync --root rig5 --to "$url" > cut.out 2> cut.err; rc_cut=$?
set -e
check "a sync against a dead server exits 4" "[ $rc_cut -eq 4 ]"
pg_server_restart
"$bin" catalog sync --root rig5 --to "$url" --json > resumed.json 2>/dev/null
check "after the restart the sync completes" "jq -e '.captures_written > 0' resumed.json >/dev/null"
"$bin" catalog pairs --catalog "$url" --rig "$(jq -r .rig_uid resumed.json)" --verdict all --json > rig5.json
"$bin" catalog pairs --root rig5 --verdict all --json > local5.json
check "rig 5 complete in the shared catalogue" "[ \$(jq length rig5.json) -eq \$(jq length local5.json) ]"

cp -a rig1 rig1-copy
set +e
"$bin" catalog sync --root rig1-copy --to "$url" 2> copy.err; rc_copy=$?
"$bin" catalog sync --root rig1 --to "not-a-url" 2> badurl.err; rc_badurl=$?
"$bin" catalog pairs --catalog "$url" --root rig1 2> both.err; rc_both=$?
"$bin" catalog pairs --root rig1 --rig x 2> rig.err; rc_rig=$?
set -e
check "a copied dataset root is refused (exit 2, says --moved)" "[ $rc_copy -eq 2 ] && grep -q -- --moved copy.err"
check "--to that is not a URL: exit 2" "[ $rc_badurl -eq 2 ]"
check "--root with --catalog: exit 2" "[ $rc_both -eq 2 ]"
check "--rig without --catalog: exit 2" "[ $rc_rig -eq 2 ]"

# Rigs whose catalogue is the PostgreSQL server itself (--catalog): four sim rigs write into it at once
# while a reader queries every rig's pairs; no row is lost or duplicated and every file resolves.
direct_rig() { "$bin" demo --root "$work/direct$1" --catalog "$url" --size 512x384 --seed "$((10 + $1))" --json > "direct$1.json" 2> "direct$1.err"; }
while_reading dreads.txt direct_rig
check "four rigs writing straight into PostgreSQL exit 0" "[ $rcs -eq 0 ]"
check "no catalog.sqlite in a rig that keeps its catalogue on the server" "[ ! -e direct1/catalog.sqlite ]"
check "the reader never saw pairs vanish while four rigs wrote" "[ \$(wc -l < dreads.txt) -ge 3 ] && sort -n -c dreads.txt"
direct_ok=yes
for i in 1 2 3 4; do
  "$bin" catalog pairs --catalog "$url" --rig "$work/direct$i" --verdict all --json > "dpairs$i.json"
  made=$(jq '.pairs.accepted + .pairs.rejected' "direct$i.json")
  [ "$(jq length "dpairs$i.json")" -eq "$made" ] && [ "$made" -gt 0 ] || direct_ok=no
  [ "$(jq '[.[] | .pair_id] | unique | length' "dpairs$i.json")" -eq "$made" ] || direct_ok=no
  jq -r '.[] | "\(.gt_sha256)  \(.rig_root)/\(.gt_path)\n\(.flare_sha256)  \(.rig_root)/\(.flare_path)"' "dpairs$i.json" \
    | sha256sum -c --quiet - || direct_ok=no
done
check "each direct rig's pairs, once each, files resolving with the catalogued hash" "[ $direct_ok = yes ]"

# With FLARERIG_CATALOG set (the lab setting flarerigd's --catalog also reads), every --root command finds
# a direct rig's catalogue on the server: stats, pairs, show, sql (read-only), verify, export, report.
d1=$work/direct1
made1=$(jq '.pairs.accepted + .pairs.rejected' direct1.json)
check "FLARERIG_CATALOG: catalog stats --root counts the rig's pairs" \
  "FLARERIG_CATALOG='$url' '$bin' catalog stats --root '$d1' --json | jq -e '.pairs.accepted + .pairs.rejected == $made1' > /dev/null"
check "FLARERIG_CATALOG: catalog pairs --root with filters, sorted" \
  "[ \"\$(FLARERIG_CATALOG='$url' '$bin' catalog pairs --root '$d1' --verdict all --sort shift --desc --json | jq length)\" -eq $made1 ]"
check "FLARERIG_CATALOG: catalog show --pair has both captures" \
  "FLARERIG_CATALOG='$url' '$bin' catalog show --root '$d1' --pair 1 --json | jq -e '.gt.kind == \"gt\" and .flare.kind == \"flare\" and (.gt.light_sources | length) > 0' > /dev/null"
# #30.2: `catalog sql` on the server runs as the rig's read-only role, made once by `catalog server init`.
set +e
FLARERIG_CATALOG="$url" "$bin" catalog sql --root "$d1" 'SELECT 1' 2> noreader.err; rc_noreader=$?
set -e
check "catalog sql on PostgreSQL before server init: exit 2, says to run it" "[ $rc_noreader -eq 2 ] && grep -q 'catalog server init' noreader.err"
check "catalog server init makes the rig's reader, its URL file 0600" \
  "FLARERIG_CATALOG='$url' '$bin' catalog server init --root '$d1' > init.out && grep -q 'role flarerig_read_' init.out && [ \"\$(stat -c %a '$d1/.flarerig-sql.url')\" = 600 ]"
check "FLARERIG_CATALOG: catalog sql reads, and refuses a write (exit 2)" \
  "[ \"\$(FLARERIG_CATALOG='$url' '$bin' catalog sql --root '$d1' --json 'SELECT count(*) AS n FROM pair' | jq '.[0].n')\" -eq $made1 ] &&
   ! FLARERIG_CATALOG='$url' '$bin' catalog sql --root '$d1' 'DELETE FROM event' 2> sqlw.err && grep -q 'read-only' sqlw.err"
# Rig 2 holds a session on the server meanwhile (pg_terminate_backend must not reach it).
psql "$url" -At -c "SELECT pg_sleep(30)" > /dev/null 2>&1 & holder=$!
sleep 0.5
uid_d2=$(psql "$url" -At -c "SELECT replace(rig_uid::text, '-', '') FROM rig_root WHERE root = '$work/direct2'")
sql_refused=yes
while IFS= read -r stmt; do
  [ -z "$stmt" ] && continue
  if FLARERIG_CATALOG="$url" "$bin" catalog sql --root "$d1" --json "$stmt" > sqlr.out 2> sqlr.err; then
    echo "accepted: $stmt -> $(head -c 200 sqlr.out)"; sql_refused=no
  fi
done <<STATEMENTS
select count(distinct rig_uid) from public.capture
select count(*) from rig_$uid_d2.capture
select lo_from_bytea(0, decode(repeat('ab', 1000000), 'hex'))
VACUUM FULL
vacuum full capture
CLUSTER capture USING capture_pkey
REINDEX TABLE capture
LISTEN flarerig
select pg_terminate_backend(pid) from pg_stat_activity where pid <> pg_backend_pid()
/* a comment */ VACUUM
STATEMENTS
check "catalog sql as the reader refuses a cross-rig read, lo_from_bytea, VACUUM FULL, CLUSTER, REINDEX, LISTEN, pg_terminate_backend" "[ $sql_refused = yes ]"
check "... rig 2's session on the server was not terminated" "kill -0 $holder 2>/dev/null"
check "... no large object was made" "[ \"\$(psql '$url' -At -c 'SELECT count(*) FROM pg_largeobject_metadata')\" = 0 ]"
kill "$holder" 2>/dev/null; wait "$holder" 2>/dev/null || true
set +e
FLARERIG_CATALOG="$url" FLARERIG_CATALOG_READER="$url" "$bin" catalog sql --root "$d1" 'SELECT 1' 2> super.err; rc_super=$?
set -e
check "catalog sql refuses to run as a superuser (exit 2)" "[ $rc_super -eq 2 ] && grep -q 'superuser' super.err"
check "FLARERIG_CATALOG: catalog verify re-hashes every file" "FLARERIG_CATALOG='$url' '$bin' catalog verify --root '$d1' | grep -q 'every file is present and unaltered'"
check "FLARERIG_CATALOG: export --root writes the accepted pairs" \
  "FLARERIG_CATALOG='$url' '$bin' export --root '$d1' --out '$work/dexport' > /dev/null && [ \$(jq .pairs '$work/dexport/manifest.json') -eq \$(jq .pairs.accepted direct1.json) ]"
check "FLARERIG_CATALOG: report --root renders the session" "FLARERIG_CATALOG='$url' '$bin' report --root '$d1' --session 1 --out '$work/d1.html' > /dev/null && grep -q '<html' '$work/d1.html'"
set +e
FLARERIG_CATALOG="$url" "$bin" catalog stats --root "$work/never-opened" 2> unknown.err; rc_unknown=$?
set -e
check "FLARERIG_CATALOG: a root the server has never seen: exit 3, says how it gets registered" "[ $rc_unknown -eq 3 ] && grep -q 'registers the root' unknown.err"

# flarerigd --catalog: a session on the daemon, killed inside a shot's transaction and restarted, finishes
# with every planned shot in the server's catalogue once and every file under the root named by a row.
FLARERIG_BIN_DIR=$(dirname "$bin")
# shellcheck source=../support/daemon_drive.sh
source "$here/../support/daemon_drive.sh"
trap 'stop_daemon; pg_server_stop; [ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
r=$work/daemonpg
psql_rig() { psql "$url" -At -v ON_ERROR_STOP=1 -c "$1" 2>/dev/null; }
rig_where="rig_uid = (SELECT rig_uid FROM rig_root WHERE root = '$r')"
FLARERIG_CRASH_AT=shot-in-transaction:3 start_daemon "$r" --catalog "$url"
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
set +e
drive "$r"; rc_first=$?
wait "$daemon" 2>/dev/null; code=$?; daemon=
start_daemon "$r" --catalog "$url"
drive "$r"; rc_second=$?
set -e
stop_daemon
check "flarerigd --catalog: killed in a shot's transaction (137), restarted, the session finishes" \
  "[ $rc_first -eq 1 ] && [ $code -eq 137 ] && [ $rc_second -eq 0 ]"
check "flarerigd --catalog: the log names the catalogue" "grep -q 'catalogue: $r on postgresql://' '$r/flarerigd.log'"
check "flarerigd --catalog: 4 flare shots once each and 1 GT in the server's catalogue" \
  "[ \"\$(psql_rig \"SELECT count(*) FILTER (WHERE kind = 'flare' AND status = 'ok') || '/' || count(*) FILTER (WHERE kind = 'gt') FROM capture WHERE $rig_where\")\" = 4/1 ] &&
   [ -z \"\$(psql_rig \"SELECT degradation_id, seq FROM capture WHERE $rig_where AND kind = 'flare' AND status = 'ok' GROUP BY 1, 2 HAVING count(*) > 1\")\" ]"
check "flarerigd --catalog: every file under sessions/ is named by a row, every row's file is there" \
  "diff <(cd '$r' && find sessions -type f | sort) <(psql_rig \"SELECT path FROM capture WHERE $rig_where AND status <> 'missing'\" | sort) > /dev/null"
"$bin" catalog stats --catalog "$url" --rig "$r" --json > daemonpg_stats.json
check "catalog stats --catalog --rig counts the daemon's session" "jq -e '.rigs[0].sessions == 1 and .rigs[0].captures.flare >= 4' daemonpg_stats.json > /dev/null"

# The server goes away mid-session and comes back: the answer given meanwhile is refused and changes
# nothing; after the restart the same daemon (no restart of flarerigd) takes the answers and finishes.
r=$work/daemonpg-outage
start_daemon "$r" --catalog "$url"
F session start --operator ana --scenes 1 --degradations 2 --shots 2 > /dev/null
F confirm > /dev/null   # the glass is clean: now the GT's position prompt
before=$(F status --json | jq -c '{state, prompt: .prompt.kind, progress}')
pg_server_crash
set +e
F confirm > outage.out 2> outage.err; rc_outage=$?
set -e
after=$(F status --json | jq -c '{state, prompt: .prompt.kind, progress}')
pg_server_restart
set +e
drive "$r"; rc_back=$?
set -e
check "server down: the answer is refused (non-zero exit), the session is as it was" "[ $rc_outage -ne 0 ] && [ '$before' = '$after' ]"
check "server back: the same flarerigd finishes the session, every shot catalogued once" \
  "[ $rc_back -eq 0 ] && kill -0 $daemon && [ \"\$(psql \"$url\" -At -c \"SELECT count(*) FROM capture WHERE kind = 'flare' AND status = 'ok' AND rig_uid = (SELECT rig_uid FROM rig_root WHERE root = '$r')\")\" = 4 ]"
stop_daemon

echo "lab_test: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
