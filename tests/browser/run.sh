#!/bin/sh
# tests/browser/run.sh GROUP MYOSHARED SOURCE_ROOT OUTDIR — runs page.test.js under Node.js
# (suite 'browser'). Without node: skipped (77), but a failure when CI=true, as page.test.js
# does without chromium or playwright-core.
if ! command -v node >/dev/null 2>&1; then
    if [ "${CI:-}" = true ]; then
        echo "FAIL: node is missing, and CI=true: the browser tests must run in CI" >&2
        exit 1
    fi
    echo "SKIP: node is missing (deploy/install-deps.sh)"
    exit 77
fi
exec node "$(dirname "$0")/page.test.js" "$@"
