#!/bin/sh
# deploy/install-deps.sh — installs what myoshare needs to build, run and test, from Debian 12's
# packages, and the OpenAPI linter and contract checker from the npm registry. Idempotent; run as
# root.
#
#   deploy/install-deps.sh          build + run + test dependencies
#   deploy/install-deps.sh --run    only what the built programs need at run time
set -eu

# GnuTLS: TLS (through libmicrohttpd) and the SHA-256 of bearer tokens (src/http/auth.c);
# libsqlite3-0: the daemon's job store; sqlite3 (the shell): online backups of it
# (docs/operations.md); libpq5: the PostgreSQL job store (--store, src/store/store_pg.c);
# libjs-dygraphs: the charting library of the planning page at / (the daemon serves it from
# /usr/share/javascript/dygraphs, --asset-dir)
run_pkgs="coinor-libipopt1v5 libcjson1 libmicrohttpd12 libgnutls30 libopenblas0-serial libsqlite3-0 sqlite3
libpq5 libjs-dygraphs"
build_pkgs="meson ninja-build pkg-config gcc coinor-libipopt-dev libcjson-dev libmicrohttpd-dev
libgnutls28-dev libsqlite3-dev libpq-dev"
# tests: schema validation (Debian's python3 + jsonschema), sanitizers (clang runtime),
# valgrind, curl for the service tests (curl and jq: also the README's walk-through, which
# tests/integration/test_readme.py runs), wrk for its load benchmark (tests/bench/service.sh),
# slowhttptest for the slow-client test and openssl for the TLS test (test_access.py).
# numpy + scipy for the benchmark's scipy baseline and its test (tests/bench/scipy_baseline.py,
# test_baseline.py) and matplotlib for the benchmark's plots (tests/bench/run).
# The OpenAPI lint (tests/api/lint.sh) uses @redocly/cli, and the contract test
# (tests/api/test_prism.py, which reads the description with python3-yaml) Stoplight Prism
# (@stoplight/prism-cli), both installed below from the npm registry into tools/ of the source
# tree (ignored by git) when Node.js >= 20.19 with npm is present; without them those two tests
# are skipped. Tests themselves never download anything.
# postgresql-15 (its server binaries and psql): the store suite and the daemon on PostgreSQL
# (store_pg, pg_*), each on a throwaway server of its own (tests/pg/pg_cluster.sh). Debian
# starts a cluster of its own on port 5432 when it installs the package; the tests do not
# use it.
# chromium (Debian's): the browser tests of the planning page (tests/browser/page.test.js),
# which drive it headless through playwright-core, installed below from the npm registry with
# the two tools above (Node.js >= 20.19 as for them); playwright never downloads a browser of
# its own (--ignore-scripts, and the tests name /usr/bin/chromium).
test_pkgs="python3 python3-jsonschema python3-yaml valgrind clang libclang-rt-14-dev curl
clang-format wrk slowhttptest openssl python3-numpy python3-scipy python3-matplotlib jq
postgresql-15 chromium"

case "${1:-}" in
--run) pkgs="$run_pkgs" ;;
"") pkgs="$run_pkgs $build_pkgs $test_pkgs" ;;
*) echo "usage: $0 [--run]" >&2; exit 2 ;;
esac

missing=""
for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "missing packages:$missing — run this script as root" >&2
        exit 1
    fi
    echo "installing:$missing" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >&2
fi
# OpenBLAS (serial: workers are processes, one solve each) makes MUMPS's dense kernels 3x
# faster than the reference BLAS; Debian selects it through the libblas.so.3 alternative.
if [ -z "${1:-}" ] && command -v npm >/dev/null 2>&1 && command -v node >/dev/null 2>&1 &&
    node -e 'const [a, b] = process.versions.node.split(".").map(Number);
             process.exit(a > 20 || (a === 20 && b >= 19) ? 0 : 1)'; then
    tools=$(cd "$(dirname "$0")/.." && pwd)/tools
    # One npm install for all three: a --no-save install removes what an earlier one put there.
    # Prism 5.16.0 declares node >= 24.18 but runs on Node.js 20 (its test passes on 20.20;
    # npm only warns). --ignore-scripts and SCARF_ANALYTICS=false: the one install script in either
    # tree is @scarf/scarf's, which reports the installation to scarf.sh. playwright-core
    # (the browser tests) has no install script; it drives Debian's chromium and never
    # downloads a browser.
    pw=$(node -p 'require(process.argv[1]).version' \
        "$tools/node_modules/playwright-core/package.json" 2>/dev/null || true)
    if ! "$tools/node_modules/.bin/redocly" --version 2>/dev/null | grep -qx 2.77.0 ||
        ! "$tools/node_modules/.bin/prism" --version 2>/dev/null | grep -qx 5.16.0 ||
        [ "$pw" != 1.66.1 ]; then
        echo "installing @redocly/cli 2.77.0, @stoplight/prism-cli 5.16.0 and playwright-core 1.66.1 into $tools" >&2
        mkdir -p "$tools"
        SCARF_ANALYTICS=false npm install --prefix "$tools" --no-audit --no-fund --no-save \
            --no-update-notifier --ignore-scripts --loglevel=error \
            @redocly/cli@2.77.0 @stoplight/prism-cli@5.16.0 playwright-core@1.66.1 >&2 ||
            echo "warning: @redocly/cli, Prism and playwright-core not installed; the OpenAPI lint, contract and browser tests will be skipped (and the browser tests fail with CI=true)" >&2
    fi
fi
echo "dependencies present" >&2
