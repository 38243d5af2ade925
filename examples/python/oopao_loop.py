"""OOPAO 1.0.0's own closed loop, run twice on the same turbulence: with OOPAO's calibrated MVM,
then with fourier_ao's Fourier reconstructor (Gerchberg, 2 iterations, real iterate) projected
on OOPAO's DM in one call (`FourierReconstructor.commands` on a `FriedDm` of the same geometry).

The configuration is the paper's SPHERE-like loop at a CI-friendly size: D = 8 m, a 20 × 20
Shack-Hartmann (OOPAO's default sampling, 6 pixels of lambda/d per lenslet, 50 % light ratio,
centre of gravity thresholded at 1 %), magnitude 8 in V, photon and 2 e- read noise; r0 = 0.15 m,
L0 = 30 m, three layers at 10 m/s; a 21 x 21 Fried DM of coupling 0.35; integrator g = 0.4 with a
one-frame delay (frame k's slopes correct from frame k + 1 on). K-band Strehl on axis from the residual OPD, |<e^{i phi}>|^2 over the pupil,
averaged over the exposure.

Units, from OOPAO's own conventions: `wfs.signal_2D` holds the x slopes in rows 0..nL-1 and the y
slopes in rows nL..2nL-1, both [row = y][col = x], in pixels of `wfs.pixel_scale` arcsec; one
pixel is pixel_scale / 206264.8 rad on the sky, so a slope in radians across d is
signal * 2 pi d * pixel_scale_rad / lambda_wfs. `dm.coefs` are metres of OPD on the valid
actuators, listed in row-major order of the (nL+1) x (nL+1) grid, as `FriedDm.valid_actuators`.

    python oopao_loop.py [N_SUBAP] [WARMUP] [EXPOSURE] [SEEDS]
"""
import sys
import time

import numpy as np
from OOPAO.Atmosphere import Atmosphere
from OOPAO.calibration.CalibrationVault import CalibrationVault
from OOPAO.calibration.InteractionMatrix import InteractionMatrix
from OOPAO.DeformableMirror import DeformableMirror
from OOPAO.ShackHartmann import ShackHartmann
from OOPAO.Source import Source
from OOPAO.Telescope import Telescope

import fourier_ao

K_BAND_M = 2.179e-6
RAD_PER_ARCSEC = np.pi / 180 / 3600
DIAMETER_M, GAIN, COUPLING, PIXELS_PER_LENSLET = 8.0, 0.4, 0.35, 6


def strehl_on_axis(opd_m, pupil):
    phasor = np.exp(1j * 2 * np.pi / K_BAND_M * opd_m[pupil > 0])
    return abs(phasor.mean()) ** 2


def build(n_subap):
    """OOPAO's telescope, star, atmosphere, DM and SH (noise-free until the loop)."""
    tel = Telescope(resolution=PIXELS_PER_LENSLET * n_subap, diameter=DIAMETER_M,
                    samplingTime=1e-3, centralObstruction=0.0)
    ngs = Source(optBand="V", magnitude=8, display_properties=False)
    ngs * tel
    atm = Atmosphere(telescope=tel, r0=0.15, L0=30, windSpeed=[10, 10, 10],
                     fractionalR0=[0.5, 0.3, 0.2], windDirection=[0, 120, 240],
                     altitude=[0, 4000, 10000])
    atm.initializeAtmosphere(tel)
    dm = DeformableMirror(telescope=tel, nSubap=n_subap, mechCoupling=COUPLING,
                          print_dm_properties=False)
    wfs = ShackHartmann(nSubap=n_subap, telescope=tel, lightRatio=0.5, threshold_cog=0.01,
                        shannon_sampling=False)
    return tel, ngs, atm, dm, wfs


def fourier_step(tel, ngs, dm, wfs):
    """fourier_ao's reconstructor and DM for OOPAO's geometry, and the per-frame increment of
    `dm.coefs` (metres) from `wfs.signal_2D`."""
    n = wfs.nSubap
    valid = np.asarray(wfs.valid_subapertures, bool)
    pitch_m = DIAMETER_M / n
    recon = fourier_ao.FourierReconstructor(valid, pitch_m=pitch_m, iterations=2, iterate="real",
                                            pixels_per_lenslet=PIXELS_PER_LENSLET)
    fdm = fourier_ao.FriedDm(valid, coupling=COUPLING, pixels_per_lenslet=PIXELS_PER_LENSLET,
                             pitch_m=pitch_m, pupil=np.asarray(tel.pupil, float))
    driven = fdm.valid_actuators
    oopao_valid = np.asarray(dm.validAct).ravel()
    if oopao_valid.dtype != bool:                     # a selection by index
        oopao_valid = np.isin(np.arange((n + 1) ** 2), oopao_valid)
    assert np.array_equal(driven.ravel(), oopao_valid), "actuator selections differ"
    wavelength_m = ngs.wavelength
    to_rad = 2 * np.pi * pitch_m * wfs.pixel_scale * RAD_PER_ARCSEC / wavelength_m
    commands = np.empty((n + 1, n + 1))

    def increment():
        s = wfs.signal_2D
        recon.commands(s[:n] * to_rad, s[n:] * to_rad, fdm, out=commands)
        return commands[driven] * (wavelength_m / (2 * np.pi))

    return increment


def run(tel, ngs, atm, dm, wfs, increment, warmup, exposure, seed):
    """One closed loop on OOPAO's screens of `seed`: K Strehl, residual rms (nm), and the
    median time of `increment` (µs)."""
    atm.generateNewPhaseScreen(seed=1000 + seed)
    tel + atm
    dm.coefs = 0
    tel.resetOPD()
    strehl, rms, times = [], [], []
    for k in range(warmup + exposure):
        atm.update()
        atm * ngs * tel * dm * wfs
        residual = tel.OPD.copy()
        t = time.perf_counter()
        step = increment()
        times.append(time.perf_counter() - t)
        dm.coefs = dm.coefs - GAIN * step   # frame k's slopes correct from frame k + 1 on
        if k >= warmup:
            strehl.append(strehl_on_axis(residual, tel.pupil))
            rms.append(np.std(residual[tel.pupil > 0]) * 1e9)
    return float(np.mean(strehl)), float(np.mean(rms)), 1e6 * float(np.median(times))


def main(n_subap=20, warmup=200, exposure=200, seeds=1):
    tel, ngs, atm, dm, wfs = build(n_subap)
    calib = InteractionMatrix(ngs, tel, dm, wfs, M2C=np.eye(dm.nValidAct), stroke=1e-8,
                              nMeasurements=50, noise="off", single_pass=False,
                              display=False, print_time=False)
    s = calib.eigenValues
    mvm = CalibrationVault(calib.D, nTrunc=int(np.sum(s <= s[0] / 30)), display=False).Mtrunc
    fourier = fourier_step(tel, ngs, dm, wfs)
    wfs.cam.photonNoise = True
    wfs.cam.readoutNoise = 2.0
    rows = {"mvm": [], "fourier": []}
    for seed in range(seeds):
        rows["mvm"].append(run(tel, ngs, atm, dm, wfs, lambda: mvm @ wfs.signal,
                               warmup, exposure, seed))
        rows["fourier"].append(run(tel, ngs, atm, dm, wfs, fourier, warmup, exposure, seed))
        for name in rows:
            k, nm, us = rows[name][-1]
            print(f"seed {seed} {name:8s} K Strehl {k:.4f}  residual {nm:.1f} nm  "
                  f"reconstruction {us:.0f} us/frame", flush=True)
    result = {name: tuple(np.mean(np.array(v), axis=0)) for name, v in rows.items()}
    print(f"{n_subap}x{n_subap}, {seeds} seed(s): K Strehl MVM {result['mvm'][0]:.4f}, "
          f"fourier_ao {result['fourier'][0]:.4f}")
    return result


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
