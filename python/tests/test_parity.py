"""The package does what the CLI does (presets, iterations="auto", the f32 real-time path, the
fast window) and what a loop needs beyond it: outputs written in place, the phase projected on a
DM, the calibrated MVM, its version and types."""

import pathlib

import numpy as np
import pytest

import fourier_ao
from test_reconstructor import circle, cli_reconstruct


def frame(n, seed=5):
    rng = np.random.default_rng(seed)
    tilt = np.full((n, n), 0.3)
    return rng.normal(size=(n, n)) + tilt, rng.normal(size=(n, n)) - 0.2


@pytest.mark.parametrize("window", [3, 4])
def test_the_single_frame_preset_equals_the_cli_default(window):
    valid = circle(40)
    sx, sy = frame(40)
    r = fourier_ao.FourierReconstructor(valid, preset="single-frame", window=window)
    assert (r.preset, r.tip_tilt) == ("single-frame", True)
    ours = r.reconstruct(sx, sy)
    cli = cli_reconstruct(sx, sy, valid, ["--window", str(window)], preset="single-frame")
    assert np.max(np.abs(ours - cli)) < 1e-12
    assert 1 <= r.last_iterations < 100


def test_auto_iterations_stop_where_the_cli_stops():
    valid = circle(20)
    sx, sy = frame(20)
    r = fourier_ao.FourierReconstructor(valid, window=3, iterations="auto", tolerance=1e-3)
    ours = r.reconstruct(sx, sy)
    cli = cli_reconstruct(sx, sy, valid, ["--window", "3", "--iterations", "auto",
                                          "--tolerance", "1e-3"])
    assert np.max(np.abs(ours - cli)) < 1e-12
    assert r.last_iterations > 2


def test_the_window_is_chosen_for_fast_transforms_by_default():
    assert fourier_ao.FourierReconstructor(circle(40)).window == 4       # N = 48, not 46
    assert fourier_ao.FourierReconstructor(circle(80)).window == 8       # N = 96, not 86
    assert fourier_ao.FourierReconstructor(circle(40), window="auto").grid_n == 48


def test_points_are_the_grid_at_the_valid_corners():
    valid = circle(40)
    sx, sy = (a.astype(np.float32) for a in frame(40))
    for precision, tol in [("f64", 1e-12), ("f32", 1e-4)]:
        for tip_tilt in (False, True):
            r = fourier_ao.FourierReconstructor(valid, precision=precision, iterate="real",
                                                tip_tilt=tip_tilt)
            points = r.reconstruct_points(sx, sy)
            assert points.dtype == (np.float32 if precision == "f32" else np.float64)
            g = r.reconstruct_grid(sx, sy)
            w = r.window
            corners = g[w:w + 40, w:w + 40][valid]
            corners = corners - corners.mean()
            assert points.shape == (r.n_valid,)
            scale = np.max(np.abs(corners))
            assert np.max(np.abs(points - corners)) < tol * scale, (precision, tip_tilt)


def test_reconstruct_into_writes_in_place_the_same_values():
    valid = circle(40)
    sx, sy = frame(40)
    r = fourier_ao.FourierReconstructor(valid, precision="f32", iterate="real")
    for what, shape in [("pupil", (240, 240)), ("grid", (48, 48)), ("points", (r.n_valid,))]:
        for dtype in (np.float64, np.float32):
            out = np.full(shape, np.nan, dtype)
            got = r.reconstruct_into(sx, sy, out, what=what)
            assert got is out
            ref = {"pupil": r.reconstruct, "grid": r.reconstruct_grid,
                   "points": r.reconstruct_points}[what](sx, sy)
            assert np.array_equal(out, ref.astype(dtype)), (what, dtype)


def test_commands_put_a_smooth_phase_on_the_dm():
    """The slopes of a low-order phase, reconstructed as a single frame and projected on the
    DM each way: the mirror's surface follows the phase inside the pupil. The Fourier
    projections do not weight by the pupil, so their fit at the pupil's edge is poorer (4.3 and
    4.5 % of the phase's rms here, against 1.7 % for the weighted least squares); the tip/tilt
    step of the single-frame preset is added on the pupil grid, so it goes with the least
    squares only."""
    n, p = 20, 6
    valid = circle(n, p)
    x = (np.arange(n * p) + 0.5) / p - n / 2                 # pitches from the centre
    X, Y = np.meshgrid(x, x)
    phase = 0.4 * X + 0.02 * (X ** 2 - Y ** 2)                # rad
    lenslet = phase.reshape(n, p, n, p)
    sx = (lenslet[:, :, :, -1] - lenslet[:, :, :, 0]).mean(axis=1) * p / (p - 1)
    sy = (lenslet[:, -1, :, :] - lenslet[:, 0, :, :]).mean(axis=2) * p / (p - 1)
    dm = fourier_ao.FriedDm(valid, coupling=0.35)
    pupil = np.repeat(np.repeat(valid, p, 0), p, 1)
    ref = phase[pupil] - phase[pupil].mean()
    for projection, tip_tilt, tolerance in [("fourier-least-squares", False, 0.06),
                                            ("deconvolution", False, 0.06),
                                            ("least-squares", True, 0.03)]:
        r = fourier_ao.FourierReconstructor(valid, window=6, preset="single-frame",
                                            tip_tilt=tip_tilt)
        a = r.commands(sx, sy, dm, projection=projection)
        assert a.shape == (n + 1, n + 1)
        assert np.all(a[~dm.valid_actuators] == 0)
        surface = dm.surface(a)[pupil]
        err = (surface - surface.mean()) - ref
        assert np.sqrt(np.mean(err ** 2)) < tolerance * np.std(ref), projection
    with pytest.raises(ValueError, match="least-squares"):
        fourier_ao.FourierReconstructor(valid, preset="single-frame").commands(sx, sy, dm)
    out = np.empty((n + 1, n + 1))
    assert r.commands(sx, sy, dm, "least-squares", out=out) is out


def test_the_calibrated_mvm_is_the_truncated_pseudo_inverse():
    rng = np.random.default_rng(9)
    d = rng.normal(size=(120, 40)) @ np.diag(np.geomspace(1, 1e-3, 40))
    full = fourier_ao.CalibratedMvm(d, threshold=0.0)
    assert full.kept == 40
    assert np.allclose(full.command_matrix, np.linalg.pinv(d), rtol=0, atol=1e-8 * 1e3)
    cut = fourier_ao.CalibratedMvm(d, threshold=1 / 30)
    s = full.singular_values
    assert cut.kept == int(np.sum(s > s[0] / 30))
    assert fourier_ao.CalibratedMvm(d, drop=5).kept == 35
    v = rng.normal(size=120)
    assert np.allclose(cut.commands(v), cut.command_matrix @ v, rtol=1e-12, atol=1e-12)


def test_version_and_typing_ship_with_the_package():
    assert fourier_ao.__version__.count(".") == 2
    root = pathlib.Path(fourier_ao.__file__).parent
    assert (root / "py.typed").exists() and (root / "_fourier_ao.pyi").exists()
    doc = fourier_ao.FourierReconstructor.__doc__
    for parameter in ("window", "iterate", "periodic", "filter", "waffle_filter", "noise_var",
                      "r0_m", "outer_scale_m", "preset", "tip_tilt", "tolerance",
                      "pyramid_modulation", "pyramid_eta", "pyramid_model"):
        assert parameter in doc, parameter
    for unit in ("rad", "metres", "arcsec", "λ/D"):
        assert unit in doc, unit


@pytest.mark.parametrize("model", ["closed-form", "gradient"])
def test_pyramid_signals_are_reconstructed_as_the_cli_does(model):
    valid = circle(20)
    sx, sy = frame(20)
    r = fourier_ao.FourierReconstructor(valid, window=3, pixels_per_lenslet=4,
                                        pyramid_modulation=3.0, pyramid_eta=0.9,
                                        pyramid_model=model)
    assert not r.tip_tilt
    ours = r.reconstruct(sx, sy)
    cli = cli_reconstruct(sx, sy, valid, ["--window", "3", "--pixels-per-lenslet", "4",
                                          "--pyramid-modulation", "3.0", "--pyramid-eta", "0.9",
                                          "--pyramid-model", model])
    assert np.max(np.abs(ours - cli)) < 1e-12


def test_pyramid_options_are_checked():
    valid = circle(20)
    for kwargs, word in [(dict(pyramid_modulation=-1.0), "pyramid_modulation"),
                         (dict(pyramid_modulation=3.0, pyramid_eta=0.0), "pyramid_eta"),
                         (dict(pyramid_modulation=3.0, pyramid_model="sinc"), "pyramid_model"),
                         (dict(pyramid_modulation=3.0, filter="fried"), "filter"),
                         (dict(pyramid_modulation=3.0, tip_tilt=True), "tip_tilt")]:
        with pytest.raises(ValueError, match=word):
            fourier_ao.FourierReconstructor(valid, **kwargs)
