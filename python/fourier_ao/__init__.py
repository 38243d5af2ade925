"""fourier-ao: Fourier-domain wave-front reconstruction with the Gerchberg extension
(Bond et al. 2017, Opt. Express 25, 11452), from Rust.

>>> import numpy as np, fourier_ao
>>> valid = np.ones((20, 20), bool)
>>> r = fourier_ao.FourierReconstructor(valid, pitch_m=0.2)
>>> phase = r.reconstruct(np.zeros((20, 20)), np.zeros((20, 20)))  # rad, 120 x 120
>>> phase.shape
(120, 120)

Conventions (as the `fourier-ao reconstruct` CLI): arrays are indexed [row = y][col = x] and
read in numpy's logical order whatever their memory layout (Fortran-ordered arrays, such as
scipy.io.loadmat returns, included); a slope is the phase difference across one lenslet pitch d
in radians at the WFS wavelength, s_x = phi(x + d/2) - phi(x - d/2) (x along the column index),
centred on the lenslet; an angle theta on the sky gives s = 2 pi d theta / lambda (OOPAO's
`wfs.pixel_scale` is in arcsec: convert it to radians first). The output phase is in radians on
the pupil pixel grid (nL*P across, pixel centres at (j + 1/2) d/P from the pupil corner), piston
removed over the valid lenslets; `reconstruct_grid` gives the N x N grid of lenslet corners
(N = nL + 2 window, the first lenslet's corner at index `window`); `reconstruct_points` the
corners of the valid lenslets alone (the real-time path).

Classes: `FourierReconstructor` (slopes -> phase), `FriedDm` (a Fried-geometry DM with
Gaussian influence functions; `FourierReconstructor.commands` projects a frame on it) and
`CalibratedMvm` (the truncated-SVD command matrix of your own interaction matrix).
"""

from ._fourier_ao import (
    MAX_ITERATIONS,
    MAX_LENSLETS,
    MAX_PIXELS_PER_LENSLET,
    MAX_WINDOW,
    CalibratedMvm,
    FourierReconstructor,
    FriedDm,
    __version__,
)

__all__ = [
    "FourierReconstructor",
    "FriedDm",
    "CalibratedMvm",
    "MAX_LENSLETS",
    "MAX_WINDOW",
    "MAX_PIXELS_PER_LENSLET",
    "MAX_ITERATIONS",
    "__version__",
]
