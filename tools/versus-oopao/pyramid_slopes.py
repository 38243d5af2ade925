"""OOPAO 1.0.0's Pyramid on 20 random phases (issue 35, P1): the test vectors of
tests/it/pyramid.rs, which runs fourier-ao's pyramid on the same phases and compares.

For 20×20 (p = 4) and 40×40 (p = 6) subapertures, modulation 0, 3 and 5 λ/D, OOPAO's defaults
(light ratio 0.5, psfCentering, n_pix_separation 2, calibModulation 50, 'slopesMaps'), noise
off, on OOPAO's own circular pupil: each phase is a sum of 30 cosines
φ = Σ a cos(2π(u·col + v·row)/N + c) whose coefficients are drawn here (numpy seed 35) and
written to phases.csv, so that both sides evaluate the same phase in float64. Written to OUT:
phases.csv, and per configuration valid_<n>_<R>.npy (the valid-pixel map) and
slopes_<n>_<R>.npy (float32, (phases · 2nL) × nL: each phase's OOPAO signal_2D, Sx over Sy,
OOPAO's signs, reference subtracted).

    python pyramid_slopes.py OUT        (tests/data/pyramid; about a minute)
"""
import csv
import os
import sys

import numpy as np
from OOPAO.Pyramid import Pyramid
from OOPAO.Source import Source
from OOPAO.Telescope import Telescope

N_PHASES, N_TERMS = 20, 30
CONFIGS = [(20, 4), (40, 6)]
MODULATIONS = [0, 3, 5]


def draw_coefficients(rng, n_sub):
    rows = []
    for k in range(N_PHASES):
        for _ in range(N_TERMS):
            u, v = rng.integers(-n_sub // 2, n_sub // 2 + 1, size=2)
            a = rng.normal() * 0.4 / (1 + np.hypot(u, v)) ** 0.5
            rows.append((n_sub, k, a, int(u), int(v), rng.uniform(0, 2 * np.pi)))
    return rows


def phase(rows, n_sub, k, n):
    col, row = np.meshgrid(np.arange(n), np.arange(n))
    phi = np.zeros((n, n))
    for (m, kk, a, u, v, c) in rows:
        if m == n_sub and kk == k:
            phi += a * np.cos(2 * np.pi * (u * col + v * row) / n + c)
    return phi


def main(out):
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(35)
    rows = [r for (n_sub, _) in CONFIGS for r in draw_coefficients(rng, n_sub)]
    with open(os.path.join(out, "phases.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["n_sub", "phase", "a", "u", "v", "c"])
        for r in rows:
            w.writerow([r[0], r[1], repr(float(r[2])), r[3], r[4], repr(float(r[5]))])
    for n_sub, p in CONFIGS:
        n = n_sub * p
        tel = Telescope(resolution=n, diameter=8.0, samplingTime=1e-3)
        ngs = Source(optBand="I", magnitude=8, display_properties=False)
        ngs * tel
        k_rad_per_m = 2 * np.pi / ngs.wavelength
        for r in MODULATIONS:
            wfs = Pyramid(nSubap=n_sub, telescope=tel, modulation=r, lightRatio=0.5)
            maps = []
            for k in range(N_PHASES):
                # OOPAO 1.0.0 carries the OPD on the source: reset, set it, propagate.
                opd = phase(rows, n_sub, k, n) / k_rad_per_m
                ngs ** tel
                ngs.OPD_no_pupil = opd.copy()
                ngs.OPD = opd * tel.pupil
                ngs * wfs
                maps.append(np.asarray(wfs.signal_2D, dtype=np.float32))
            np.save(os.path.join(out, f"valid_{n_sub}_{r}.npy"), np.asarray(wfs.validI4Q, dtype=np.uint8))
            np.save(os.path.join(out, f"slopes_{n_sub}_{r}.npy"), np.concatenate(maps))
            print(f"{n_sub}x{n_sub} R {r}: {int(np.sum(wfs.validI4Q))} valid, signal rms "
                  f"{float(np.std(np.stack(maps))):.4f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
