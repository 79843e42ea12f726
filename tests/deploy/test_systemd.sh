#!/bin/bash
# tests/deploy/test_systemd.sh — deploy/systemd/myoshared.service passes `systemd-analyze verify`
# (with ExecStart pointed at the built binary) and keeps its hardening. Exit 77 without
# systemd-analyze.
#
# usage: test_systemd.sh MYOSHARED SOURCE_ROOT
set -u
exe=$(readlink -f "$1")
root=$2
unit=$root/deploy/systemd/myoshared.service
command -v systemd-analyze >/dev/null 2>&1 || { echo "no systemd-analyze: skipping"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sed "s|/usr/local/bin/myoshared|$exe|" "$unit" >"$tmp/myoshared.service"
fail=0
out=$(SYSTEMD_LOG_LEVEL=warning systemd-analyze verify --man=no "$tmp/myoshared.service" 2>&1)
rc=$?
# outside a booted systemd (containers, chroots) verify cannot reach the manager's bus; the
# unit file itself is still parsed and any error in it reported with the file's name
if [ $rc -ne 0 ] && ! echo "$out" | grep -q "myoshared.service"; then
    echo "systemd-analyze verify cannot run here: skipping"
    echo "$out"
    exit 77
fi
if echo "$out" | grep -q "myoshared.service"; then
    echo "FAIL: systemd-analyze verify:"
    echo "$out"
    fail=1
fi
# the exposure score of `systemd-analyze security` (0 best, 10 worst) stays low
if systemd-analyze security --help 2>/dev/null | grep -q -- --offline; then
    sec=$(systemd-analyze security --offline=yes --threshold=25 "$tmp/myoshared.service" 2>&1)
    [ $? -eq 0 ] || { echo "FAIL: exposure above 2.5:"; echo "$sec" | tail -3; fail=1; }
    echo "$sec" | grep "Overall exposure"
fi
for key in DynamicUser=yes ProtectSystem=strict NoNewPrivileges=yes KillMode=mixed ExecReload= \
    PrivateDevices=yes CapabilityBoundingSet= LimitNOFILE= TasksMax= MemoryMax= \
    StateDirectory=myoshare; do
    grep -q "^$key" "$unit" || { echo "FAIL: $key missing"; fail=1; }
done
# every option the unit passes is one the daemon knows (it parses them and exits on --help)
opts=$(sed -n '/^ExecStart=/,/[^\\]$/p' "$unit" | sed 's/^ExecStart=[^ ]*//; s/\\$//' | tr -s ' \n' ' ')
opts=${opts//\$MYOSHARED_OPTS/} # from the optional EnvironmentFile: empty by default
"$exe" $opts --help >/dev/null || { echo "FAIL: myoshared rejects the unit's options: $opts"; fail=1; }
[ $fail -eq 0 ] && echo "ok: the unit verifies"
exit $fail
