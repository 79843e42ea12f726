#!/bin/bash
# tests/pg/pg_cluster.sh — a throwaway PostgreSQL server for one test, on a Unix socket in a
# temporary directory (listen_addresses='': no TCP port at all).
#
#   tests/pg/pg_cluster.sh run CMD [ARGS...]
#       initdb a cluster in a new temporary directory, start it, create the database
#       myoshare, run CMD with PGHOST (the socket directory), PGPORT, PGUSER=postgres and
#       PGDATABASE=myoshare set (so `postgresql://` names it), MYO_TEST_PG_URL (the same as a
#       URL) and MYO_TEST_PG_CTL (a command taking stop or start, for tests that restart the
#       server); then stop the server (immediately: nothing in it is kept) and remove the
#       directory, also when CMD fails or the script is interrupted. Exits with CMD's status;
#       77 (skipped) when PostgreSQL's server binaries are not installed, 99 when the cluster
#       cannot be started.
#   tests/pg/pg_cluster.sh ctl DIR stop|start
#       stops (immediately, like a crash) or starts that cluster again.
#
# initdb and the server refuse to run as root: as root they run as the user nobody, who owns
# the temporary directory. The server trusts every connection on its socket (-A trust), which
# only the processes of this machine can reach; fsync is off, as nothing here outlives the test.
set -u

PG_BIN=${PG_BIN:-}
if [ -z "$PG_BIN" ]; then
    for d in /usr/lib/postgresql/*/bin; do
        [ -x "$d/initdb" ] && PG_BIN=$d
    done
fi
if [ -z "$PG_BIN" ] || [ ! -x "$PG_BIN/initdb" ] || [ ! -x "$PG_BIN/pg_ctl" ]; then
    echo "PostgreSQL's server (initdb, pg_ctl) is not installed: skipped" \
        "(deploy/install-deps.sh installs postgresql-15)" >&2
    exit 77
fi

as_owner() { # runs a server program as the cluster's owner
    if [ "$(id -u)" -eq 0 ]; then
        runuser -u nobody -- "$@"
    else
        "$@"
    fi
}

ctl() { # DIR stop|start
    local dir=$1
    case "$2" in
    stop) as_owner "$PG_BIN/pg_ctl" -D "$dir/data" -m immediate -w stop >>"$dir/ctl.log" 2>&1 ;;
    start)
        as_owner "$PG_BIN/pg_ctl" -D "$dir/data" -l "$dir/server.log" -w -t 120 \
            -o "-k $dir -c listen_addresses='' -c fsync=off" start >>"$dir/ctl.log" 2>&1
        ;;
    *) echo "usage: $0 ctl DIR stop|start" >&2; return 2 ;;
    esac
}

case "${1:-}" in
ctl)
    [ $# -eq 3 ] || { echo "usage: $0 ctl DIR stop|start" >&2; exit 2; }
    ctl "$2" "$3"
    exit $?
    ;;
run) shift ;;
*) echo "usage: $0 run CMD [ARGS...] | ctl DIR stop|start" >&2; exit 2 ;;
esac
[ $# -ge 1 ] || { echo "usage: $0 run CMD [ARGS...]" >&2; exit 2; }

dir=$(mktemp -d /tmp/myo-pg-XXXXXX) || exit 99
[ "$(id -u)" -eq 0 ] && chown nobody "$dir"
chmod 0755 "$dir"
cleanup() {
    if [ -f "$dir/data/postmaster.pid" ]; then
        as_owner "$PG_BIN/pg_ctl" -D "$dir/data" -m immediate -w stop >>"$dir/ctl.log" 2>&1
    fi
    rm -rf "$dir"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() {
    echo "pg_cluster.sh: $1" >&2
    for f in "$dir/ctl.log" "$dir/server.log"; do
        [ -f "$f" ] && sed 's/^/  /' "$f" >&2
    done
    exit 99
}

as_owner "$PG_BIN/initdb" -D "$dir/data" -A trust -U postgres --no-sync >"$dir/ctl.log" 2>&1 ||
    fail "initdb failed"
ctl "$dir" start || fail "the server did not start"
export PGHOST=$dir PGPORT=5432 PGUSER=postgres PGDATABASE=postgres
export PATH="$PG_BIN:$PATH"
psql -X -q -h "$dir" -U postgres -d postgres -c "CREATE DATABASE myoshare" >>"$dir/ctl.log" 2>&1 ||
    fail "cannot create the database"
export PGDATABASE=myoshare
export MYO_TEST_PG_URL="postgresql:///myoshare?host=$dir&user=postgres"
export MYO_TEST_PG_CTL="$(cd "$(dirname "$0")" && pwd)/$(basename "$0") ctl $dir"
"$@"
rc=$?
if [ $rc -ne 0 ] && [ $rc -ne 77 ] && [ -f "$dir/server.log" ]; then
    echo "--- the server's log:" >&2
    tail -n 40 "$dir/server.log" >&2
fi
exit $rc
