#!/usr/bin/env bash
# Interleaved timing of the 40×40 and 80×80 edge-corrected frame (f64) against libFTR, and of the
# f32 Gerchberg-2 frame, old core against new, in one process (short rounds in turn, so a drift of
# the machine's speed hits all of them alike). Not part of CI: it needs FFTW and a libFTR checkout.
#
#   tools/versus-libftr/run.sh LIBFTR_SRC [OLD_REV] [ROUNDS]
#
# LIBFTR_SRC: libFTR's folder (github.com/alexrudy/FTR, cextern/libFTR); OLD_REV: the commit whose
# fourier-ao-core is "old" (default db4ecba, before the speed work); Debian: apt-get install
# libfftw3-dev.
set -euo pipefail
src=$(cd "$1" && pwd); old_rev=${2:-db4ecba}; rounds=${3:-150}
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../.." && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
mkdir -p "$work/lib" "$work/old" "$work/harness/src"
(cd "$work/lib" && gcc -O3 -march=native -c -I"$src/src" "$src/src/ftr.c" "$src/src/slopemanage.c" && ar rcs libftr.a ftr.o slopemanage.o)
git -C "$repo" archive "$old_rev" crates/fourier-ao-core | tar -x -C "$work/old"
old_valid_points=0
grep -q "fn reconstruct_valid_points" "$work/old/crates/fourier-ao-core/src/reconstruct/fourier.rs" && old_valid_points=1
sed -i 's/^name = "fourier-ao-core"/name = "fourier-ao-core-old"/; s/^name = "fourier_ao_core"/name = "fourier_ao_core_old"/' \
  "$work/old/crates/fourier-ao-core/Cargo.toml"
cp "$here/src/main.rs" "$work/harness/src/"; cp "$here/build.rs" "$work/harness/"
cat > "$work/harness/Cargo.toml" <<TOML
[package]
name = "versus-libftr"
version = "0.1.0"
edition = "2024"
[dependencies]
new = { package = "fourier-ao-core", path = "$repo/crates/fourier-ao-core" }
old = { package = "fourier-ao-core-old", path = "$work/old/crates/fourier-ao-core" }
ndarray = "0.16"
num-complex = "0.4"
rustfft = "6.4"
[workspace]
TOML
cd "$work/harness"
OLD_VALID_POINTS=$old_valid_points LIBFTR_LIB="$work/lib" CARGO_TARGET_DIR="${VERSUS_TARGET:-$HOME/.cache/fourier-ao/versus-target}" \
  cargo run --release -q -- "$rounds"
