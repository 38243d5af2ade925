#!/usr/bin/env bash
# The OOPAO side of ext-dm-peer: installs OOPAO 1.0.0 from PyPI into a throw-away venv and runs
# the same SPHERE-like closed loop (sphere_like.py) on SEEDS seeds, writing OUT (CSV: per-seed K
# Strehl, residual rms, wall time per frame, the interaction matrix's time). Not part of CI: it
# takes about 10 minutes for 10 seeds on 2 cores.
#
#   tools/versus-oopao/run.sh [SEEDS] [OUT]
set -euo pipefail
seeds=${1:-10}
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../.." && pwd)
out=${2:-$repo/results/tables/versus_oopao.csv}
venv=${OOPAO_VENV:-$HOME/.cache/fourier-ao/oopao-venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q oopao==1.0.0
cd "$(mktemp -d)" && "$venv/bin/python" "$here/sphere_like.py" "$seeds" "$out"
