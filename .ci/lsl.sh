#!/usr/bin/env bash
# LSL checks for CI, called from .ci/run after the install step (needs .venv).
# The real-liblsl tests confine liblsl to this machine (tests/lsl/lsl_api.cfg). Where
# tcpdump is available, this script also checks that claim: it captures LSL's ports and
# every multicast/broadcast address on the non-loopback interfaces while the real-liblsl
# tests run, and fails if a single packet shows up there. Nothing is installed here.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
FILTER='udp port 16571 or portrange 16572-16604 or net 224.0.0.0/4 or host 255.255.255.255'
TESTS="tests/lsl/test_real_outlet_inlet.py tests/lsl/test_fake_vs_real.py"
if ! command -v tcpdump >/dev/null 2>&1 || [ "$(id -u)" -ne 0 ]; then
    echo "ci/lsl: tcpdump (as root) not available; the loopback-only check is skipped (the tests still run in the suite)"
    exit 0
fi
dir=$(mktemp -d)
pids=()
for ifc in $(ls /sys/class/net); do
    [ "$ifc" = lo ] && continue
    [ "$(cat /sys/class/net/$ifc/operstate 2>/dev/null)" = down ] && continue
    tcpdump -i "$ifc" -n -U -w "$dir/$ifc.pcap" "$FILTER" 2>"$dir/$ifc.err" &
    pids+=($!)
done
sleep 2
set +e
$PY -m pytest -q -p no:cacheprovider $TESTS
code=$?
set -e
sleep 1
for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
wait 2>/dev/null || true
leaked=0
for f in "$dir"/*.pcap; do
    [ -e "$f" ] || continue
    n=$(tcpdump -n -r "$f" 2>/dev/null | wc -l)
    echo "ci/lsl: $(basename "$f" .pcap): $n LSL/multicast packets"
    leaked=$((leaked + n))
done
rm -rf "$dir"
if [ "$code" -ne 0 ]; then echo "ci/lsl: real-liblsl tests failed (pytest exit $code)"; exit "$code"; fi
if [ "$leaked" -ne 0 ]; then echo "ci/lsl: error: LSL traffic left the machine"; exit 1; fi
echo "ci/lsl: LSL stayed on loopback"
