"""The OOPAO side of ext-dm-peer (issue 12): the same SPHERE-like configuration run in OOPAO, so
fourier-ao's calibrated-MVM loop can be compared with the simulator it is set up like.

D = 8 m, 240-px binary circular pupil, 40 × 40 SH with OOPAO's default non-Shannon sampling
(6 pixels of λ/d per lenslet), lenslets valid at ≥ 50 % light, centre of gravity thresholded at
1 % of the frame's maximum, magnitude 8 in V (550 nm), photon noise and 2 e⁻ read noise;
r0 = 0.15 m at 500 nm, L0 = 30 m, three layers (0.5 / 0.3 / 0.2, 10 m/s towards 0° / 120° /
240°); a DM of coupling 0.35 on OOPAO's default actuator selection; a zonal push–pull
interaction matrix on the noise-free SH, inverted keeping σ > σ_max/30; integrator g = 0.4
with the paper's one-frame delay (the slopes of frame k correct from frame k + 1); 300 frames to
converge, then a 200-frame exposure. K Strehl (2.179 µm, fourier-ao's K band) on axis from the
residual OPD each frame, |⟨e^{iφ}⟩|² over the pupil, averaged over the exposure (fourier-ao's
long-exposure "OTF" Strehl).

    python sphere_like.py SEEDS OUT.csv [PUPIL.npy OBSTRUCTION LABEL [THRESHOLD [STROKE
                          [N_SUB PX SENSOR MODULATION]]]]

With PUPIL.npy (a 240 × 240 mask written by `fourier-ao pupil`, ext-dm-pupils, issue 41) the
telescope takes that binary pupil and the DM's radius rule the obstruction ratio OBSTRUCTION (as
fourier-ao's: actuators inside ε D/2 − d/2 dropped); OUT then has the columns pupil,
threshold_cog, stroke_m, modes_kept, modes, petal_rms_nm (rms over the exposure of the residual's piston per connected
pupil fragment, relative to the pupil mean; 0 for a pupil of one fragment). THRESHOLD replaces
the centre-of-gravity threshold (default 0.01 of the frame's brightest pixel), STROKE the
push–pull stroke of the interaction matrix (default 1e-8 m); N_SUB and PX the subapertures and
pupil pixels per subaperture (40, 6), SENSOR "sh" or "pyramid" (OOPAO's Pyramid, light ratio
0.5, its defaults otherwise) and MODULATION its radius in λ/D (ext-pyramid-peer, issue 35).
"""
import csv
import sys
import time

import numpy as np
from OOPAO.Atmosphere import Atmosphere
from OOPAO.calibration.CalibrationVault import CalibrationVault
from OOPAO.calibration.InteractionMatrix import InteractionMatrix
from OOPAO.DeformableMirror import DeformableMirror
from OOPAO.Pyramid import Pyramid
from OOPAO.ShackHartmann import ShackHartmann
from OOPAO.Source import Source
from OOPAO.Telescope import Telescope

K_BAND_M = 2.179e-6
WARMUP, EXPOSURE, GAIN = 300, 200, 0.4


def strehl_on_axis(opd_m, pupil):
    phasor = np.exp(1j * 2 * np.pi / K_BAND_M * opd_m[pupil > 0])
    return abs(phasor.mean()) ** 2


def fragments(pupil):
    """Label of each lit pixel's 4-connected pupil fragment (0 outside), and their count."""
    from scipy.ndimage import label
    return label(pupil > 0)


def petal_pistons_nm(opd_m, labels, n):
    """Piston of each fragment relative to the pupil mean, nm."""
    lit = labels > 0
    mean = opd_m[lit].mean()
    return [(opd_m[labels == k].mean() - mean) * 1e9 for k in range(1, n + 1)]


def main(seeds, out, pupil_file=None, obstruction=0.0, name=None, threshold=0.01, stroke=1e-8,
         n_sub=40, px=6, sensor="sh", modulation=3.0):
    pupil = None if pupil_file is None else np.load(pupil_file) > 0.5
    tel = Telescope(resolution=n_sub * px, diameter=8.0, samplingTime=1e-3,
                    centralObstruction=obstruction, pupil=pupil)
    ngs = Source(optBand="V", magnitude=8, display_properties=False)
    ngs * tel
    atm = Atmosphere(telescope=tel, r0=0.15, L0=30, windSpeed=[10, 10, 10],
                     fractionalR0=[0.5, 0.3, 0.2], windDirection=[0, 120, 240],
                     altitude=[0, 4000, 10000])
    atm.initializeAtmosphere(tel)
    dm = DeformableMirror(telescope=tel, nSubap=n_sub, mechCoupling=0.35,
                          print_dm_properties=False)
    if sensor == "pyramid":
        wfs = Pyramid(nSubap=n_sub, telescope=tel, modulation=modulation, lightRatio=0.5)
    else:
        wfs = ShackHartmann(nSubap=n_sub, telescope=tel, lightRatio=0.5,
                            threshold_cog=threshold, shannon_sampling=False)
    t0 = time.time()
    calib = InteractionMatrix(ngs, tel, dm, wfs, M2C=np.eye(dm.nValidAct), stroke=stroke,
                              nMeasurements=50, noise="off", single_pass=False)
    t_im = time.time() - t0
    s = calib.eigenValues
    n_trunc = int(np.sum(s <= s[0] / 30))
    reconstructor = CalibrationVault(calib.D, nTrunc=n_trunc).Mtrunc
    print(f"valid actuators {dm.nValidAct}, signals {calib.D.shape[0]}, "
          f"interaction matrix {t_im:.1f} s, kept {len(s) - n_trunc} of {len(s)} modes")
    wfs.cam.photonNoise = True
    wfs.cam.readoutNoise = 2.0
    labels, n_frag = fragments(tel.pupil)
    rows = []
    for seed in range(seeds):
        atm.generateNewPhaseScreen(seed=1000 + seed)
        tel + atm
        dm.coefs = 0
        tel.resetOPD()
        strehl, rms, petals = [], [], []
        t0 = time.time()
        for k in range(WARMUP + EXPOSURE):
            atm.update()
            atm * ngs * tel * dm * wfs
            residual = tel.OPD.copy()
            dm.coefs = dm.coefs - GAIN * reconstructor @ wfs.signal
            if k >= WARMUP:
                strehl.append(strehl_on_axis(residual, tel.pupil))
                rms.append(np.std(residual[tel.pupil > 0]) * 1e9)
                if n_frag > 1:
                    petals.append(petal_pistons_nm(residual, labels, n_frag))
        wall = (time.time() - t0) / (WARMUP + EXPOSURE)
        petal = float(np.sqrt(np.mean(np.square(petals)))) if petals else 0.0
        rows.append((seed, float(np.mean(strehl)), float(np.mean(rms)), wall, petal))
        print(f"seed {seed}: K Strehl {rows[-1][1]:.4f}, residual {rows[-1][2]:.1f} nm, "
              f"petal rms {petal:.1f} nm, {wall * 1e3:.1f} ms/frame", flush=True)
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        if name is None:
            w.writerow(["seed", "strehl_k", "residual_rms_nm", "wall_s_per_frame",
                        "valid_actuators", "valid_lenslets", "interaction_matrix_s"])
            for r in rows:
                w.writerow([*r[:4], dm.nValidAct, calib.D.shape[0] // 2, t_im])
        else:
            w.writerow(["pupil", "threshold_cog", "stroke_m", "seed", "strehl_k",
                        "residual_rms_nm", "petal_rms_nm", "valid_actuators", "valid_lenslets",
                        "modes_kept", "modes"])
            for seed, k, r, _, petal in rows:
                w.writerow([name, threshold, stroke, seed, k, r, petal, dm.nValidAct,
                            calib.D.shape[0] // 2, len(s) - n_trunc, len(s)])
    if name is not None:
        np.save(out.replace(".csv", "_sigma.npy"), np.asarray(s))


if __name__ == "__main__":
    if len(sys.argv) > 3:
        extra = sys.argv[8:12]
        main(int(sys.argv[1]), sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5],
             *(float(t) for t in sys.argv[6:8]),
             *[f(v) for f, v in zip((int, int, str, float), extra)])
    else:
        main(int(sys.argv[1]), sys.argv[2])
