"""OOPAO 1.0.0's pyramid frame time (issue 35, speed): the propagation `ngs * wfs` of a random
phase through OOPAO's Pyramid, for 20×20 (p = 4) and 40×40 (p = 6) subapertures at modulation
0, 3 and 5 λ/D, OOPAO's defaults (light ratio 0.5, psfCentering, 'slopesMaps'), photon and read
noise on, beside `fourier-ao bench`'s `pyramid-wfs` rows. OOPAO runs with the threads it is given
(THREADS, set through the environment of run.sh); each configuration takes the fastest of REPEATS
runs of FRAMES frames, as `bench` takes the fastest pass.

    python pyramid_speed.py OUT.csv THREADS
"""
import csv
import sys
import time

import numpy as np
from OOPAO.Detector import Detector
from OOPAO.Pyramid import Pyramid
from OOPAO.Source import Source
from OOPAO.Telescope import Telescope

CONFIGS = [(20, 4, 10), (40, 6, 3)]
MODULATIONS = [0, 3, 5]
REPEATS = 3


def main(out, threads):
    rows = []
    rng = np.random.default_rng(39)
    for n_sub, p, frames in CONFIGS:
        n = n_sub * p
        tel = Telescope(resolution=n, diameter=8.0, samplingTime=1e-3)
        ngs = Source(optBand="I", magnitude=8, display_properties=False)
        ngs * tel
        for r in MODULATIONS:
            wfs = Pyramid(nSubap=n_sub, telescope=tel, modulation=r, lightRatio=0.5)
            wfs.cam.photonNoise = True
            wfs.cam.readoutNoise = 1.0
            opd = rng.uniform(-1.7, 1.7, (n, n)) * ngs.wavelength / (2 * np.pi)
            best = float("inf")
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                for _ in range(frames):
                    ngs ** tel
                    ngs.OPD_no_pupil = opd.copy()
                    ngs.OPD = opd * tel.pupil
                    ngs * wfs
                best = min(best, (time.perf_counter() - t0) / frames)
            rows.append((n_sub, p, r, wfs.nTheta, threads, best * 1e6))
            print(f"{n_sub}x{n_sub} R {r}: {wfs.nTheta} points, {best * 1e3:.1f} ms/frame "
                  f"({threads} threads)", flush=True)
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["n_lenslets", "pixels_per_lenslet", "modulation_lambda_over_d",
                    "modulation_points", "threads", "us_per_frame"])
        w.writerows(rows)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
