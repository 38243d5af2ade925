"""Bad input raises a Python exception naming the parameter, never aborts the interpreter; long
calls honour Ctrl-C; the GIL is released during a frame; one object shared by threads works.
Each bad case runs in its own interpreter, so an abort (SIGABRT) fails the test instead of
ending the run."""

import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import fourier_ao


def run_python(code, timeout=120):
    """`code` in a fresh interpreter; its exit code and output."""
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, timeout=timeout)
    return p.returncode, p.stdout + p.stderr


BAD_CONSTRUCTIONS = [
    ("np.ones((20, 20), bool), window=100000", "ValueError", "window"),
    ("np.ones((20, 20), bool), window=-1", "ValueError", "window"),
    ("np.ones((20, 20), bool), pixels_per_lenslet=10**6", "ValueError", "pixels_per_lenslet"),
    ("np.ones((20, 20), bool), pixels_per_lenslet=0", "ValueError", "pixels_per_lenslet"),
    ("np.ones((5000, 5000), bool)", "ValueError", "valid"),
    ("np.ones((2048, 2048), bool), pixels_per_lenslet=64, window=4", "MemoryError", "pixels_per_lenslet"),
    ("np.ones((20, 20), bool), iterations=10**12", "ValueError", "iterations"),
    ("np.ones((20, 20), bool), iterations=10**40", "ValueError", "iterations"),
    ("np.ones((20, 20), bool), iterations=-3", "ValueError", "iterations"),
    ("np.ones((20, 20), bool), iterations='forever'", "ValueError", "iterations"),
    ("np.ones((20, 20), bool), max_iterations=10**9, iterations='auto'", "ValueError", "max_iterations"),
    ("np.ones((20, 20), bool), preset='open-loop'", "ValueError", "preset"),
    ("np.ones((20, 20), bool), window='fast'", "ValueError", "window"),
]


@pytest.mark.parametrize("args, error, parameter", BAD_CONSTRUCTIONS)
def test_bad_construction_raises_instead_of_aborting(args, error, parameter):
    code, out = run_python(f"""
        import numpy as np, fourier_ao
        try:
            fourier_ao.FourierReconstructor({args})
        except {error} as e:
            assert "{parameter}" in str(e), str(e)
            print("raised:", e)
        else:
            raise SystemExit("no {error}")
    """)
    assert code == 0, out
    assert "raised:" in out


@pytest.mark.parametrize("call, error, what", [
    ("r.reconstruct_into(sx, sy, np.empty((120, 120), np.float32))", "ValueError", "dtype"),
    ("r.reconstruct_into(sx, sy, np.empty((120, 120), order='F'))", "ValueError", "C-contiguous"),
    ("r.reconstruct_into(sx, sy, np.empty((26, 26)))", "ValueError", "shape"),
    ("r.reconstruct_into(sx, sy, np.empty(5), what='nope')", "ValueError", "what"),
    ("r.commands(sx, sy, fourier_ao.FriedDm(np.ones((10, 10), bool)))", "ValueError", "dm"),
    ("r.commands(sx, sy, fourier_ao.FriedDm(np.ones((20, 20), bool)), projection='x')", "ValueError", "projection"),
    ("fourier_ao.FriedDm(np.ones((20, 20), bool), coupling=1.5)", "ValueError", "coupling"),
    ("fourier_ao.CalibratedMvm(np.zeros((4, 2)))", "ValueError", "svd"),
    ("fourier_ao.CalibratedMvm(np.full((4, 2), np.nan))", "ValueError", "NaN"),
])
def test_bad_calls_raise_instead_of_aborting(call, error, what):
    code, out = run_python(f"""
        import numpy as np, fourier_ao
        r = fourier_ao.FourierReconstructor(np.ones((20, 20), bool), window=3)
        sx = sy = np.zeros((20, 20))
        try:
            {call}
        except {error} as e:
            assert "{what}" in str(e), str(e)
            print("raised:", e)
        else:
            raise SystemExit("no {error}")
    """)
    assert code == 0, out
    assert "raised:" in out


def test_ctrl_c_interrupts_a_long_call():
    """A frame of many seconds (512 x 512 lenslets, 1000 Gerchberg iterations) raises
    KeyboardInterrupt when SIGINT arrives a fraction of a second into it."""
    code, out = run_python("""
        import os, signal, threading, time, numpy as np, fourier_ao
        # Python's own Ctrl-C handler, also where the parent process ignores SIGINT (a job
        # started in the background of a non-interactive shell inherits SIGINT ignored).
        signal.signal(signal.SIGINT, signal.default_int_handler)
        r = fourier_ao.FourierReconstructor(np.ones((512, 512), bool), iterations=1000,
                                            pixels_per_lenslet=2)
        sx = np.random.default_rng(0).normal(size=(512, 512))
        threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        t = time.perf_counter()
        try:
            r.reconstruct_grid(sx, sx)
        except KeyboardInterrupt:
            print(f"interrupted after {time.perf_counter() - t:.2f} s")
            os._exit(0)
        raise SystemExit("the call ran to its end")
    """)
    assert code == 0, out
    assert "interrupted" in out


def test_the_gil_is_released_during_a_frame():
    """While a thread runs a long frame, this thread keeps running Python: with the GIL held it
    could not run a line until the frame ended."""
    r = fourier_ao.FourierReconstructor(np.ones((128, 128), bool), iterations=400,
                                        pixels_per_lenslet=2)
    sx = np.random.default_rng(1).normal(size=(128, 128))
    started = threading.Event()

    def work():
        started.set()
        r.reconstruct_grid(sx, sx)

    t = threading.Thread(target=work)
    t.start()
    started.wait()
    spins = 0
    while t.is_alive():
        spins += 1
    t.join()
    assert spins > 10_000, spins


def test_one_object_shared_by_threads_gives_the_serial_results():
    valid = np.ones((40, 40), bool)
    r = fourier_ao.FourierReconstructor(valid)
    rng = np.random.default_rng(2)
    frames = rng.normal(size=(8, 2, 40, 40))
    serial = [r.reconstruct(*f) for f in frames]
    results = [[None] * len(frames) for _ in range(4)]
    errors = []

    def work(k):
        try:
            for i, f in enumerate(frames):
                results[k][i] = r.reconstruct(*f)
        except Exception as e:  # noqa: BLE001 - the test reports any
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for k in range(4):
        for i in range(len(frames)):
            assert np.array_equal(results[k][i], serial[i]), (k, i)
