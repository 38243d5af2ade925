"""The Python package against the CLI and the 20x20 test vectors; bad inputs; reuse; speed.

Run by `.ci/run` after `maturin build`; FOURIER_AO_BIN names the CLI binary (`fourier-ao`)."""

import json
import os
import pathlib
import subprocess
import tempfile

import numpy as np
import pytest

import fourier_ao

ROOT = pathlib.Path(__file__).resolve().parents[2]
VECTORS = ROOT / "tests" / "data" / "reconstructor-20x20"
CLI = os.environ.get("FOURIER_AO_BIN")


def load(name):
    return np.load(VECTORS / name)


def masked_rms(a, b, mask):
    d = (a - b)[mask > 0]
    return float(np.sqrt(np.mean((d - d.mean()) ** 2)))


def cli_reconstruct(sx, sy, valid, args, preset="closed-loop"):
    """The CLI on the same inputs (by default its loop preset, the class's): the pupil-grid
    phase."""
    if not CLI:
        pytest.skip("FOURIER_AO_BIN not set (run through .ci/run)")
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        np.save(d / "sx.npy", sx)
        np.save(d / "sy.npy", sy)
        np.save(d / "valid.npy", valid.astype(np.float64))
        cmd = [CLI, "reconstruct", "--preset", preset, "--slopes-x", d / "sx.npy",
               "--slopes-y", d / "sy.npy", "--valid", d / "valid.npy", "--out", d / "phase.npy", *args]
        subprocess.run([str(c) for c in cmd], check=True, capture_output=True)
        return np.load(d / "phase.npy")


def test_matches_the_test_vectors_and_the_cli():
    sx, sy, valid, pupil = (load(f) for f in ("slopes_x.npy", "slopes_y.npy", "valid.npy", "pupil.npy"))
    cases = json.loads((VECTORS / "cases.json").read_text())["cases"]
    for case in cases:
        r = fourier_ao.FourierReconstructor(
            valid, pitch_m=0.2, window=case["window"], extension=case["extension"],
            iterations=case["iterations"], periodic=case["periodic"])
        ours = r.reconstruct(sx, sy)
        theirs = load(case["file"])
        assert ours.shape == (120, 120) and ours.dtype == np.float64
        assert masked_rms(ours, theirs, pupil) < 1e-8, case["file"]
        cli = cli_reconstruct(sx, sy, valid, [
            "--window", str(case["window"]), "--extension", case["extension"],
            "--iterations", str(case["iterations"]), *(["--periodic"] if case["periodic"] else [])])
        assert np.max(np.abs(ours - cli)) < 1e-12, case["file"]


def circle(n_lenslets, samples=6):
    n = n_lenslets * samples
    c = (np.arange(n) + 0.5 - n / 2) ** 2
    pupil = (c[:, None] + c[None, :]) <= (n / 2) ** 2
    frac = pupil.reshape(n_lenslets, samples, n_lenslets, samples).mean(axis=(1, 3))
    return frac >= 0.5


def test_a_40x40_case_equals_the_cli_in_both_precisions():
    valid = circle(40)
    rng = np.random.default_rng(1)
    sx, sy = rng.normal(size=(2, 40, 40))
    args = dict(window=3, extension="gerchberg", iterations=2, periodic=False)
    r64 = fourier_ao.FourierReconstructor(valid, **args)
    ours = r64.reconstruct(sx, sy)
    cli = cli_reconstruct(sx, sy, valid, ["--window", "3", "--iterations", "2"])
    assert np.max(np.abs(ours - cli)) < 1e-12
    r32 = fourier_ao.FourierReconstructor(valid, precision="f32", **args)
    f32 = r32.reconstruct(sx.astype(np.float32), sy.astype(np.float32))
    cli32 = cli_reconstruct(sx, sy, valid, ["--window", "3", "--iterations", "2", "--precision", "f32"])
    assert np.max(np.abs(f32 - cli32)) < 1e-6 * np.max(np.abs(cli32))
    assert np.sqrt(np.mean((f32 - ours) ** 2)) < 1e-5 * np.sqrt(np.mean(ours ** 2))


def test_the_grid_phase_has_the_grid_shape():
    r = fourier_ao.FourierReconstructor(circle(20), window=3)
    g = r.reconstruct_grid(np.zeros((20, 20)), np.zeros((20, 20)))
    assert g.shape == (26, 26) == (r.grid_n, r.grid_n)
    assert (r.n_lenslets, r.pupil_side, r.precision) == (20, 120, "f64")


@pytest.mark.parametrize("sx, message", [
    (np.zeros((20, 19)), "shape"),
    (np.zeros((20, 20), dtype=np.int64), "dtype"),
    (np.full((20, 20), np.nan), "NaN"),
    ([[0.0] * 20] * 20, "numpy"),
    (np.zeros((20, 20, 1)), "shape"),
])
def test_bad_slopes_raise_value_error(sx, message):
    r = fourier_ao.FourierReconstructor(circle(20))
    with pytest.raises(ValueError, match=message):
        r.reconstruct(sx, np.zeros((20, 20)))


@pytest.mark.parametrize("kwargs, message", [
    (dict(valid=np.ones((20, 19))), "square"),
    (dict(valid=np.zeros((20, 20))), "no valid lenslet"),
    (dict(valid=np.ones((20, 20)), extension="nope"), "extension"),
    (dict(valid=np.ones((20, 20)), window=0, extension="edge"), "window"),
    (dict(valid=np.ones((20, 20)), window=2, precision="f16"), "precision"),
    (dict(valid=np.ones((21, 21))), "odd"),
    (dict(valid=np.ones((20, 20)), gamma=1.0), "noise_var"),
    (dict(valid=np.ones((20, 20)), pitch_m=-1.0), "pitch"),
])
def test_bad_configurations_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fourier_ao.FourierReconstructor(**kwargs)


def test_a_reused_object_equals_fresh_ones_over_1000_frames():
    valid = circle(20)
    rng = np.random.default_rng(2)
    frames = rng.normal(size=(1000, 2, 20, 20))
    r = fourier_ao.FourierReconstructor(valid, extension="gerchberg", iterations=3, periodic=True)
    kept = {}
    for k, (sx, sy) in enumerate(frames):
        out = r.reconstruct(sx, sy)
        if k in (0, 1, 499, 999):
            kept[k] = out
    for k, out in kept.items():
        fresh = fourier_ao.FourierReconstructor(valid, extension="gerchberg", iterations=3, periodic=True)
        assert np.array_equal(out, fresh.reconstruct(*frames[k])), k


def test_non_contiguous_input_gives_the_contiguous_result():
    valid = circle(20)
    rng = np.random.default_rng(3)
    big = rng.normal(size=(40, 40))
    r = fourier_ao.FourierReconstructor(valid)
    a = r.reconstruct(big[::2, ::2], big[1::2, 1::2])
    b = r.reconstruct(np.ascontiguousarray(big[::2, ::2]), np.ascontiguousarray(big[1::2, 1::2]))
    assert np.array_equal(a, b)
