#!/usr/bin/env bash
# The OOPAO side of ext-dm-peer and ext-dm-pupils: installs OOPAO 1.0.0 from PyPI into a
# throw-away venv and runs the same SPHERE-like closed loop (sphere_like.py) on SEEDS seeds.
# Not part of CI.
#
#   tools/versus-oopao/run.sh [SEEDS] [OUT]
#       ext-dm-peer: OOPAO's own circular pupil; OUT defaults to results/tables/versus_oopao.csv
#       (per-seed K Strehl, residual rms, wall time per frame, the interaction matrix's time);
#       about 10 minutes for 10 seeds on 2 cores.
#   tools/versus-oopao/run.sh pupils [SEEDS] [OUT]
#       ext-dm-pupils (issue 41): the circle, annulus, VLT UT3 and ELT-mini masks fourier-ao runs
#       on (written by `fourier-ao pupil`, with the obstruction fraction of its DM's radius rule),
#       then the VLT without the centre-of-gravity threshold and the circle, VLT and ELT-mini
#       calibrated with a 50 nm stroke; SEEDS (default 4) seeds each, about 30 minutes on 2
#       cores; OUT defaults to results/tables/versus_oopao_pupils.csv.
#   tools/versus-oopao/run.sh pyramid [SEEDS] [OUT]
#       ext-pyramid-peer (issue 35): the same loop with OOPAO's Pyramid (20 × 20, 4 px, R = 3 λ/D)
#       on the circle fourier-ao runs on, SEEDS (default 4) seeds, about 3 minutes; OUT defaults
#       to results/tables/versus_oopao_pyramid.csv.
#   tools/versus-oopao/run.sh pyramid-speed [OUT]
#       OOPAO's pyramid frame time (pyramid_speed.py: 20×20 and 40×40, R 0/3/5, one thread and
#       the machine's two), beside `fourier-ao bench`'s pyramid-wfs rows; run right after `bench`
#       on the same machine; about 2 minutes. OUT defaults to
#       results/tables/versus_oopao_pyramid_speed.csv.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../.." && pwd)
venv=${OOPAO_VENV:-$HOME/.cache/fourier-ao/oopao-venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q oopao==1.0.0 scipy
if [ "${1:-}" = pyramid-speed ]; then
  out=${2:-$repo/results/tables/versus_oopao_pyramid_speed.csv}
  work=$(mktemp -d)
  (cd "$work" && OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMEXPR_NUM_THREADS=1 \
    "$venv/bin/python" "$here/pyramid_speed.py" "$work/one.csv" 1)
  (cd "$work" && "$venv/bin/python" "$here/pyramid_speed.py" "$work/two.csv" 2)
  { cat "$work/one.csv"; tail -n +2 "$work/two.csv"; } > "$out"
  exit 0
fi
if [ "${1:-}" = pyramid ]; then
  seeds=${2:-4}
  out=${3:-$repo/results/tables/versus_oopao_pyramid.csv}
  bin="$repo/target/release/fourier-ao"
  [ -x "$bin" ] || (cd "$repo" && cargo build --release --quiet)
  work=$(mktemp -d)
  "$bin" pupil "$repo/experiments/ext-pyramid-peer.toml" "$work/circle.npy"
  (cd "$work" && "$venv/bin/python" "$here/sphere_like.py" "$seeds" "$work/pyramid.csv" \
    "$work/circle.npy" 0 circle 0.01 1e-08 20 4 pyramid 3.0)
  mv "$work/pyramid.csv" "$out"
  exit 0
fi
if [ "${1:-}" != pupils ]; then
  seeds=${1:-10}
  out=${2:-$repo/results/tables/versus_oopao.csv}
  cd "$(mktemp -d)" && "$venv/bin/python" "$here/sphere_like.py" "$seeds" "$out"
  exit 0
fi
seeds=${2:-4}
out=${3:-$repo/results/tables/versus_oopao_pupils.csv}
exp="$repo/experiments/ext-dm-pupils.toml"
bin="$repo/target/release/fourier-ao"
[ -x "$bin" ] || (cd "$repo" && cargo build --release --quiet)
work=$(mktemp -d)
runs=()
# pupil, centre-of-gravity threshold, push–pull stroke (m)
while read -r name threshold stroke; do
  # the mask and the obstruction fraction of the DM's radius rule, both as fourier-ao has them
  said=$("$bin" pupil "$exp" "$work/$name.npy" --case "$name | calibrated MVM")
  echo "$said"
  obstruction=$(sed -n 's/.*obstruction fraction \([0-9.e-]*\) .*/\1/p' <<<"$said")
  csv="$work/$name-$threshold-$stroke.csv"
  (cd "$work" && "$venv/bin/python" "$here/sphere_like.py" "$seeds" "$csv" \
    "$work/$name.npy" "$obstruction" "$name" "$threshold" "$stroke")
  runs+=("$csv")
done <<'RUNS'
circle 0.01 1e-08
annulus 0.01 1e-08
vlt 0.01 1e-08
elt-mini 0.01 1e-08
vlt 0.0 1e-08
circle 0.01 5e-08
vlt 0.01 5e-08
elt-mini 0.01 5e-08
RUNS
{ head -1 "${runs[0]}"; for f in "${runs[@]}"; do tail -n +2 "$f"; done; } > "$out.tmp"
mv "$out.tmp" "$out"
