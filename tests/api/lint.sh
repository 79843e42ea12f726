#!/bin/bash
# tests/api/lint.sh — lints api/openapi.yaml with @redocly/cli (suite 'schema').
#
# usage: lint.sh SOURCE_ROOT
# @redocly/cli 2.77.0 is installed by deploy/install-deps.sh into SOURCE_ROOT/tools (from the npm
# registry; tests never download anything). Exit 77 (skip) when it is not there; 1 when the
# document has lint errors.
set -u
root=$1
version=2.77.0
redocly=$root/tools/node_modules/.bin/redocly
if ! "$redocly" --version 2>/dev/null | grep -qx "$version"; then
    echo "@redocly/cli $version is not in $root/tools (deploy/install-deps.sh installs it): skipping"
    exit 77
fi
# nothing leaves the machine: no usage telemetry, no update check (both are on by default)
export REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true
cd "$root/api" || exit 99
"$redocly" lint --config redocly.yaml --format stylish openapi.yaml
