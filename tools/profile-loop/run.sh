#!/usr/bin/env bash
# Where a closed-loop frame goes: `perf record` (DWARF call graphs) over one `bench --e2e-loop`
# loop on one pinned core, then the samples inside the loop split by part of the frame
# (split.py). Not part of CI: it needs `perf` and a release build.
#
#   tools/profile-loop/run.sh "LOOP LABEL TEXT" [SAMPLES_PER_S]
#
# e.g. "sphere-like closed loop gerchberg", "ELT 39 m 80x80 closed loop gerchberg 2 (diffractive".
set -euo pipefail
label=$1; rate=${2:-400}
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../.." && pwd)
bin=${FOURIER_AO_BIN:-${CARGO_TARGET_DIR:-$repo/target}/release/fourier-ao}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
taskset -c 1 perf record -q -F "$rate" --call-graph dwarf,65528 -o "$work/perf.data" \
  "$bin" bench --e2e-loop "$label" | tee "$work/bench.txt" | tail -1
perf script -i "$work/perf.data" -F ip,sym 2>/dev/null > "$work/stacks.txt"
python3 "$here/split.py" "$work/stacks.txt" "$work/bench.txt"
