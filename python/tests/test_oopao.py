"""fourier_ao inside OOPAO 1.0.0's own closed loop (examples/python/oopao_loop.py): the units and
signs documented for OOPAO's signals hold, and the Fourier loop is within one K-Strehl point of
OOPAO's calibrated MVM on the same turbulence. `.ci/run` installs OOPAO into the test venv."""

import pathlib
import sys

import numpy as np
import pytest

OOPAO = pytest.importorskip("OOPAO", reason="OOPAO 1.0.0 is installed by .ci/run")
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples" / "python"))
import oopao_loop  # noqa: E402


def test_oopao_signals_convert_to_radians_across_d_as_documented():
    """A DM tilt seen by OOPAO's SH, converted as documented (pixels of `pixel_scale` arcsec),
    against the phase difference across d of the same OPD on the central lenslets: the same
    sign, and the same scale but for OOPAO's slope-unit normalisation, which divides by the
    mean response of all valid lenslets, partially lit ones included (about 1.15 here). A unit
    left in arcsec, a missing 2π or λ/2d pixels would be off by 10⁵, 6 or 2."""
    tel, ngs, _atm, dm, wfs = oopao_loop.build(20)
    n, p = 20, oopao_loop.PIXELS_PER_LENSLET
    d = oopao_loop.DIAMETER_M / n
    dm.coefs = 50e-9 * dm.coordinates[:, 0] / 4.0                    # a tilt along x, metres
    tel.resetOPD()
    ngs * tel * dm * wfs
    phase = 2 * np.pi / ngs.wavelength * tel.OPD
    lenslets = phase.reshape(n, p, n, p)
    across_d = (lenslets[:, :, :, -1] - lenslets[:, :, :, 0]).mean(axis=1) * p / (p - 1)
    to_rad = 2 * np.pi * d * wfs.pixel_scale * oopao_loop.RAD_PER_ARCSEC / ngs.wavelength
    centre = np.s_[6:14, 6:14]
    ratio = float(np.mean(wfs.signal_2D[:n][centre] * to_rad) / np.mean(across_d[centre]))
    assert 1.0 < ratio < 1.3, ratio
    assert abs(np.mean(wfs.signal_2D[n:][centre])) < 0.02 * abs(np.mean(wfs.signal_2D[:n][centre]))


def test_the_fourier_loop_is_within_one_point_of_oopaos_mvm(capsys):
    result = oopao_loop.main(n_subap=20, warmup=200, exposure=200, seeds=1)
    mvm, fourier = result["mvm"][0], result["fourier"][0]
    with capsys.disabled():
        print(f"\nOOPAO 20x20 loop, K Strehl: MVM {mvm:.4f}, fourier_ao {fourier:.4f}; "
              f"reconstruction per frame: MVM {result['mvm'][2]:.0f} us, "
              f"fourier_ao {result['fourier'][2]:.0f} us")
    assert mvm > 0.5, "OOPAO's own loop did not close"
    assert fourier > mvm - 0.01, (fourier, mvm)
