#!/bin/bash
# tests/api/lint.sh — lints api/openapi.yaml with @redocly/cli (suite 'schema').
#
# usage: lint.sh SOURCE_ROOT CACHE_DIR
# @redocly/cli 2.77.0 is installed from the npm registry into CACHE_DIR on the first run (a
# directory under the build dir; nothing is installed globally) and reused afterwards.
# Exit 77 (skip) when npm or node is missing, or when the package cannot be installed
# (no network); 1 when the document has lint errors.
set -u
root=$1
cache=$2
version=2.77.0
redocly=$cache/node_modules/.bin/redocly
if [ ! -x "$redocly" ] || ! "$redocly" --version 2>/dev/null | grep -qx "$version"; then
    command -v npm >/dev/null 2>&1 && command -v node >/dev/null 2>&1 ||
        { echo "npm or node is not installed: skipping"; exit 77; }
    # @redocly/cli 2.x needs Node.js >= 20.19 (Debian 12 ships 18)
    node -e 'const [a, b] = process.versions.node.split(".").map(Number);
             process.exit(a > 20 || (a === 20 && b >= 19) ? 0 : 1)' ||
        { echo "Node.js $(node --version) is older than 20.19: skipping"; exit 77; }
    mkdir -p "$cache"
    echo "installing @redocly/cli@$version into $cache" >&2
    if ! npm install --prefix "$cache" --no-audit --no-fund --no-save --loglevel=error \
        "@redocly/cli@$version" >"$cache/npm-install.log" 2>&1; then
        tail -20 "$cache/npm-install.log"
        echo "cannot install @redocly/cli@$version: skipping"
        exit 77
    fi
fi
cd "$root/api" || exit 99
"$redocly" lint --config redocly.yaml --format stylish openapi.yaml
