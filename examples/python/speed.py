"""Per-frame time of fourier_ao.FourierReconstructor.reconstruct from Python, and the call
overhead over the same work timed in Rust (`native_grid_us`). Usage: python speed.py"""

import time

import numpy as np

import fourier_ao


def circle(n_lenslets, samples=6):
    n = n_lenslets * samples
    c = (np.arange(n) + 0.5 - n / 2) ** 2
    frac = ((c[:, None] + c[None, :]) <= (n / 2) ** 2).reshape(n_lenslets, samples, n_lenslets, samples)
    return frac.mean(axis=(1, 3)) >= 0.5


def median_us(f, sx, sy, calls):
    for _ in range(calls // 5 + 1):
        f(sx, sy)
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        f(sx, sy)
        times.append(time.perf_counter() - t)
    return 1e6 * float(np.median(times))


print("| lenslets | precision | window | reconstruct (pupil grid) | reconstruct_grid | same work in Rust | Python overhead |")
print("|---|---|---|---|---|---|---|")
for n, window in [(40, 4), (80, 4)]:
    for precision, dtype in [("f64", np.float64), ("f32", np.float32)]:
        sx, sy = np.random.default_rng(4).normal(size=(2, n, n)).astype(dtype)
        r = fourier_ao.FourierReconstructor(circle(n), window=window, extension="gerchberg",
                                            iterations=2, iterate="real", precision=precision)
        pupil = median_us(r.reconstruct, sx, sy, 300)
        grid = median_us(r.reconstruct_grid, sx, sy, 300)
        native = r.native_grid_us(sx, sy, 300)
        print(f"| {n}×{n} | {precision} | {window} | {pupil:.1f} µs | {grid:.1f} µs | {native:.1f} µs | {grid - native:.1f} µs |")
