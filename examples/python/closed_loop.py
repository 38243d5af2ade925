"""A closed AO loop in numpy with fourier-ao's reconstructor (Gerchberg, 2 iterations) inside:
von Karman phase screens in frozen flow, a geometric Shack-Hartmann written in numpy, an
integrator with a one-frame delay, and the K-band Strehl from the residual (Marechal).
Usage: python closed_loop.py

Slopes from another simulator: OOPAO's `wfs.signal_2D` is in pixels of lambda/d at lambda;
multiply by 2*pi*d*pixel_scale/lambda for radians across d; its rows 0..nL-1 are x and
nL..2nL-1 are y, both already [row = y][col = x]."""

import warnings

import numpy as np

import fourier_ao

N_LENSLETS, P, D = 20, 6, 4.0                 # 20x20 lenslets over 4 m, 6 pixels per lenslet
PITCH = D / N_LENSLETS
N_PX = N_LENSLETS * P
WFS_M, SCI_M = 0.55e-6, 2.179e-6              # V-band WFS, K-band science
R0_M, L0_M, WIND_M_PER_S, FRAME_S = 0.15, 30.0, 10.0, 1e-3
GAIN, FRAMES, WARMUP = 0.5, 200, 50


def von_karman_screen(n, dx, rng):
    """A periodic FFT screen, radians at the WFS wavelength."""
    f = np.fft.fftfreq(n, dx)
    f2 = f[:, None] ** 2 + f[None, :] ** 2
    psd = 0.0229 * R0_M ** (-5 / 3) * (f2 + 1 / L0_M ** 2) ** (-11 / 6)
    psd[0, 0] = 0
    c = (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n))) * np.sqrt(psd) / (n * dx)
    return np.real(np.fft.ifft2(c)) * n * n


def geometric_slopes(phase, lit):
    """Per lenslet, the mean over its pixel rows of phase(last lit) - phase(first lit), rescaled
    to one pitch (the d - d_px difference of the paper's Rigaut filter): rad across d."""
    ph = np.where(lit, phase, np.nan).reshape(N_LENSLETS, P, N_LENSLETS, P)
    with warnings.catch_warnings():  # dark lenslets have no lit row: their slope is 0
        warnings.simplefilter("ignore", RuntimeWarning)
        sx = np.nanmean(ph[:, :, :, -1] - ph[:, :, :, 0], axis=1) * P / (P - 1)
        sy = np.nanmean(ph[:, -1, :, :] - ph[:, 0, :, :], axis=2) * P / (P - 1)
    return np.nan_to_num(sx), np.nan_to_num(sy)


def main():
    rng = np.random.default_rng(0)
    c = (np.arange(N_PX) + 0.5 - N_PX / 2) ** 2
    pupil = (c[:, None] + c[None, :]) <= (N_PX / 2) ** 2
    valid = pupil.reshape(N_LENSLETS, P, N_LENSLETS, P).mean(axis=(1, 3)) >= 0.5
    full = pupil & np.repeat(np.repeat(valid, P, 0), P, 1)   # lenslets read in full
    screen = von_karman_screen(4 * N_PX, PITCH / P, rng)
    recon = fourier_ao.FourierReconstructor(valid, pitch_m=PITCH, window=3,
                                            extension="gerchberg", iterations=2)
    correction = np.zeros((N_PX, N_PX))
    pending = np.zeros((N_PX, N_PX))
    shift_px = WIND_M_PER_S * FRAME_S / (PITCH / P)
    strehl = []
    for k in range(FRAMES + WARMUP):
        x0 = int(round(k * shift_px))
        turbulence = screen[:N_PX, x0:x0 + N_PX]
        residual = turbulence - correction
        sx, sy = geometric_slopes(residual, full)
        correction += pending                          # last frame's update arrives now
        pending = GAIN * recon.reconstruct(sx, sy)     # one-frame delay
        r = residual[pupil] - residual[pupil].mean()
        strehl.append(np.exp(-np.mean(r ** 2) * (WFS_M / SCI_M) ** 2))
    print(f"{N_LENSLETS}x{N_LENSLETS} lenslets, r0 {R0_M} m: K-band Strehl (Marechal) over the last "
          f"{FRAMES} frames {np.mean(strehl[WARMUP:]):.3f} (first frame {strehl[0]:.3f})")


if __name__ == "__main__":
    main()
