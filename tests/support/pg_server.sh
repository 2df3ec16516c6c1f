# A real PostgreSQL server for the integration scripts (the shell twin of tests/support/pg_server.h).
# Source it, then:  pg_server_start DIR   (sets PG_URL; as root the server runs as nobody)
#                   pg_server_crash / pg_server_restart / pg_server_stop
# Listens on a Unix socket in DIR only. Register `pg_server_stop` in your EXIT trap.
PG_BIN=/usr/lib/postgresql/15/bin

_pg_as_server_user() {
  if [ "$(id -u)" -eq 0 ]; then setpriv --reuid=nobody --regid=nogroup --clear-groups -- "$@"; else "$@"; fi
}

pg_server_start() {
  PG_DIR="$1"
  mkdir -p "$PG_DIR"
  [ "$(id -u)" -eq 0 ] && chown nobody:nogroup "$PG_DIR"
  _pg_as_server_user "$PG_BIN/initdb" -D "$PG_DIR/data" -U flarerig --auth=trust -E UTF8 --no-sync >"$PG_DIR/initdb.log" 2>&1 ||
    { cat "$PG_DIR/initdb.log" >&2; return 1; }
  pg_server_restart
  PG_URL="postgresql://flarerig@/postgres?host=$PG_DIR"
}

pg_server_restart() {
  _pg_as_server_user "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -l "$PG_DIR/server.log" -w \
    -o "-c listen_addresses='' -k $PG_DIR -c fsync=off" start >/dev/null
}

pg_server_crash() { _pg_as_server_user "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -m immediate -w stop >/dev/null; }

pg_server_stop() {
  [ -n "${PG_DIR:-}" ] && [ -f "$PG_DIR/data/postmaster.pid" ] &&
    _pg_as_server_user "$PG_BIN/pg_ctl" -D "$PG_DIR/data" -m fast -w stop >/dev/null 2>&1
  return 0
}
