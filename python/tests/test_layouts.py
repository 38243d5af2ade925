"""Every memory layout numpy can hand over is read in numpy's logical order: the same impulse and
the same screen in C order, Fortran order, as a transpose, strided, with negative strides and as a
broadcast view give the C-order result bit for bit, in both precisions and for every output."""

import numpy as np
import pytest

import fourier_ao

N = 40


def circle(n_lenslets, samples=6):
    n = n_lenslets * samples
    c = (np.arange(n) + 0.5 - n / 2) ** 2
    pupil = (c[:, None] + c[None, :]) <= (n / 2) ** 2
    return pupil.reshape(n_lenslets, samples, n_lenslets, samples).mean(axis=(1, 3)) >= 0.5


def impulse(dtype):
    """An x-slope impulse at lenslet (row 10, col 25): its transpose would sit at (25, 10)."""
    sx = np.zeros((N, N), dtype)
    sx[10, 25] = 1.0
    return sx, np.zeros((N, N), dtype)


def screen(dtype):
    rng = np.random.default_rng(7)
    return tuple(rng.normal(size=(2, N, N)).astype(dtype))


def layouts(a):
    """`a` (C order) in every other layout, each equal to `a` element by element."""
    big = np.zeros((2 * N, 3 * N), a.dtype)
    big[::2, ::3] = a
    flipped = np.ascontiguousarray(a[::-1, ::-1])
    yield "fortran", np.asfortranarray(a)
    yield "transpose", np.ascontiguousarray(a.T).T
    yield "strided", big[::2, ::3]
    yield "negative-stride", flipped[::-1, ::-1]
    yield "column-reversed", np.ascontiguousarray(a[:, ::-1])[:, ::-1]


@pytest.mark.parametrize("precision", ["f64", "f32"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("make", [impulse, screen])
def test_every_layout_gives_the_c_order_result(precision, dtype, make):
    r = fourier_ao.FourierReconstructor(circle(N), precision=precision)
    sx, sy = make(dtype)
    for call in (r.reconstruct, r.reconstruct_grid, r.reconstruct_points):
        ref = call(sx, sy)
        for name, x in layouts(sx):
            for name_y, y in layouts(sy):
                assert np.array_equal(call(x, y), ref), (call.__name__, name, name_y)


def test_an_impulse_comes_back_where_it_was_put():
    """An x-slope impulse at lenslet (10, 25) is the largest step of the grid phase along x,
    between the corners of that lenslet (rows 10-11, columns 25 -> 26), in every layout."""
    r = fourier_ao.FourierReconstructor(np.ones((N, N), bool), window=4)
    sx, sy = impulse(np.float64)
    w = r.window
    for name, x in [("c", sx), *layouts(sx)]:
        step = np.diff(r.reconstruct_grid(x, sy), axis=1)
        row, col = np.unravel_index(np.argmax(step), step.shape)
        assert row - w in (10, 11) and col - w == 25, (name, row - w, col - w)


def test_broadcast_views_are_read_as_their_values():
    r = fourier_ao.FourierReconstructor(circle(N))
    ramp = np.linspace(-1, 1, N)
    x = np.broadcast_to(ramp, (N, N))          # strides (0, 8): every row the same
    y = np.broadcast_to(ramp[:, None], (N, N))  # strides (8, 0)
    assert x.strides[0] == 0 and y.strides[1] == 0
    ref = r.reconstruct(np.ascontiguousarray(x), np.ascontiguousarray(y))
    assert np.array_equal(r.reconstruct(x, y), ref)


def test_matlab_data_in_fortran_order_is_not_transposed():
    """What scipy.io.loadmat returns is Fortran-ordered: the same values as the C array."""
    r = fourier_ao.FourierReconstructor(circle(N))
    sx, sy = screen(np.float64)
    fx, fy = np.asfortranarray(sx), np.asfortranarray(sy)
    assert fx.flags.f_contiguous and not fx.flags.c_contiguous
    transposed = r.reconstruct(sx.T.copy(), sy.T.copy())
    ours = r.reconstruct(fx, fy)
    assert np.array_equal(ours, r.reconstruct(sx, sy))
    assert not np.allclose(ours, transposed)


def test_dm_commands_and_the_mvm_read_every_layout():
    valid = circle(N)
    r = fourier_ao.FourierReconstructor(valid)
    dm = fourier_ao.FriedDm(valid)
    sx, sy = screen(np.float64)
    for projection in ("fourier-least-squares", "least-squares"):
        ref = r.commands(sx, sy, dm, projection=projection)
        for name, x in layouts(sx):
            assert np.array_equal(r.commands(x, sy, dm, projection=projection), ref), name
    rng = np.random.default_rng(3)
    d = rng.normal(size=(60, 20))
    mvm = fourier_ao.CalibratedMvm(d, threshold=0.0)
    s = rng.normal(size=60)
    ref = mvm.commands(s)
    assert np.array_equal(mvm.commands(np.ascontiguousarray(s[::-1])[::-1]), ref)
    assert np.array_equal(mvm.commands(np.repeat(s, 2)[::2]), ref)
    assert np.array_equal(
        fourier_ao.CalibratedMvm(np.asfortranarray(d), threshold=0.0).command_matrix,
        mvm.command_matrix,
    )
