"""The speed of fourier_ao from Python: per-frame medians of each call against the same work timed
in Rust in the same run on the same object (`native_us`; for the points, the frame the Rust bench
times), the committed Rust bench row of the same configuration for reference (another run, maybe
another machine: results/tables/bench.csv), two objects in two threads against one thread, and
FTR + DM projection against a dense MVM product of OOPAO's size.

    python python/benchmarks/speed.py [--pin CORE]

Run it on an idle machine; `--pin` keeps the process on one core (Linux), as the Rust bench is.
"""

import argparse
import csv
import os
import pathlib
import threading
import time

import numpy as np

import fourier_ao

ROOT = pathlib.Path(__file__).resolve().parents[2]


def circle(n_lenslets, samples=6):
    n = n_lenslets * samples
    c = (np.arange(n) + 0.5 - n / 2) ** 2
    frac = ((c[:, None] + c[None, :]) <= (n / 2) ** 2).reshape(n_lenslets, samples, n_lenslets, samples)
    return frac.mean(axis=(1, 3)) >= 0.5


def median_us(f, calls):
    for _ in range(calls // 5 + 1):
        f()
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return 1e6 * float(np.median(times))


def rust_bench_row(n, precision):
    """The committed Rust bench's Gerchberg-2 real-iterate frame (µs, window) at n lenslets."""
    path = ROOT / "results" / "tables" / "bench.csv"
    if not path.exists():
        return None
    for row in csv.DictReader(path.open()):
        if (row["n_lenslets"], row["reconstructor"], row["iterations"], row["precision"],
                row["iterate"]) == (str(n), "fourier-gerchberg", "2", precision, "real"):
            return float(row["us_per_frame"]), int(row["window"])
    return None


def frames_table():
    print("| lenslets | precision | window | call | from Python | same work in Rust | "
          "Python / Rust | committed Rust bench |")
    print("|---|---|---|---|---|---|---|---|")
    for n in (40, 80):
        for precision, dtype in (("f32", np.float32), ("f64", np.float64)):
            sx, sy = np.random.default_rng(4).normal(size=(2, n, n)).astype(dtype)
            r = fourier_ao.FourierReconstructor(circle(n), iterations=2, iterate="real",
                                                precision=precision)
            points = np.empty(r.n_valid, dtype)
            pupil = np.empty((r.pupil_side, r.pupil_side))
            bench = rust_bench_row(n, precision)
            calls = [
                ("reconstruct_into(points)", lambda: r.reconstruct_into(sx, sy, points, "points"),
                 r.native_us(sx, sy, 2000, "points")),
                ("reconstruct_points", lambda: r.reconstruct_points(sx, sy),
                 r.native_us(sx, sy, 2000, "points")),
                ("reconstruct (pupil grid)", lambda: r.reconstruct(sx, sy),
                 r.native_us(sx, sy, 300, "pupil")),
                ("reconstruct_into(pupil)", lambda: r.reconstruct_into(sx, sy, pupil),
                 r.native_us(sx, sy, 300, "pupil")),
            ]
            for name, call, native in calls:
                us = median_us(call, 2000 if "points" in name else 300)
                native_s, ratio = (f"{native:.1f} µs", f"{us / native:.2f}") if native else ("", "")
                bench_s = (f"{bench[0]:.1f} µs" if bench and "points" in name
                           and bench[1] == r.window else "")
                print(f"| {n}×{n} | {precision} | {r.window} | `{name}` | {us:.1f} µs | "
                      f"{native_s} | {ratio} | {bench_s} |")


def threads_table():
    """Two objects in two threads: the wall time of 2 × K frames against one thread doing K."""
    n, frames = 80, 400
    sx, sy = np.random.default_rng(5).normal(size=(2, n, n))
    objs = [fourier_ao.FourierReconstructor(circle(n), iterations=2) for _ in range(2)]

    def work(r):
        for _ in range(frames):
            r.reconstruct_grid(sx, sy)

    t = time.perf_counter()
    work(objs[0])
    one = time.perf_counter() - t
    threads = [threading.Thread(target=work, args=(r,)) for r in objs]
    t = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    two = time.perf_counter() - t
    print(f"\nTwo objects in two threads ({n}×{n}, f64 complex, {frames} frames each): "
          f"{two:.2f} s for twice the frames one thread does in {one:.2f} s "
          f"(speed-up {2 * one / two:.2f} on {os.cpu_count()} cores).")


def projection_table():
    """FTR + projection on the DM against OOPAO's per-frame reconstruction, a dense product of
    its command matrix (valid actuators × 2 valid lenslets) with the slope vector."""
    print("\n| lenslets | FTR + Fourier projection (f64, real iterate) | "
          "FTR + least-squares projection | dense MVM (numpy, OOPAO's size) |")
    print("|---|---|---|---|")
    for n in (20, 40):
        valid = circle(n)
        sx, sy = np.random.default_rng(6).normal(size=(2, n, n)) * 0.1
        r = fourier_ao.FourierReconstructor(valid, iterations=2, iterate="real")
        dm = fourier_ao.FriedDm(valid)
        out = np.empty((n + 1, n + 1))
        fourier = median_us(lambda: r.commands(sx, sy, dm, out=out), 300)
        lsq = median_us(lambda: r.commands(sx, sy, dm, "least-squares", out=out), 100)
        m = np.random.default_rng(7).normal(size=(dm.n_valid, 2 * int(valid.sum())))
        s = np.random.default_rng(8).normal(size=m.shape[1])
        mvm = median_us(lambda: m @ s, 300)
        print(f"| {n}×{n} | {fourier:.0f} µs | {lsq:.0f} µs | {mvm:.0f} µs |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pin", type=int, help="run on this core only (Linux)")
    args = ap.parse_args()
    if args.pin is not None and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.pin})
    print(f"fourier_ao {fourier_ao.__version__}, numpy {np.__version__}\n")
    frames_table()
    if args.pin is None:
        threads_table()
    projection_table()


if __name__ == "__main__":
    main()
