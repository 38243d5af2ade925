"""Splits the samples of one closed loop (`perf script` output, DWARF call stacks) into the parts
of its frame.

A sample belongs to the loop when its stack holds `control::frame::run` (setup and the timings
after the run are left out; so are the few stacks whose unwinding stopped short of it, counted
apart). It counts for every part whose function is on its stack (callees included); a part whose
name starts with spaces is inside the one above it. Milliseconds are the part's share of the
loop's samples times the frame time the bench printed.
"""
import re
import sys

PARTS = [
    ("atmosphere", "screens: Keys interpolation of the layers", ["FrozenFlow::opd_m"]),
    ("wfs", "corrector residual (turbulence − correction)", ["Corrector>::residual"]),
    ("wfs", "field phasors A·e^{iφ}", ["SpotOptics::fill_field"]),
    ("wfs", "spot DFTs", ["SpotOptics::spot_from_field"]),
    ("wfs", "read-out (photon + read noise)", ["Detector::read_out"]),
    ("wfs", "  of it: the random draws",
     ["StandardNormal as rand::distr", "RejectionMethod<F> as rand", "refill_wide",
      "random::chacha8"]),
    ("wfs", "centre of gravity", ["CentroidEstimator::slopes"]),
    ("reconstruction", "FTR frame (extension, filter, transforms)",
     ["FourierReconstructor<T>>::reconstruct"]),
    ("reconstruction", "pupil-grid interpolation + piston", ["PupilInterpolator<T>::interpolate"]),
    ("reconstruction", "integrator + delay line", ["DelayLine::cycle"]),
    ("science", "on-axis Strehl (phasors at λ_sci, sums)", ["ScienceCamera::strehl_on_axis"]),
    ("science", "residual and turbulence rms", ["metrics::masked_variance"]),
    ("science", "petal pistons", ["PetalMetric::pistons"]),
]


def stacks(path):
    """Yields each sample's stack as one string of its function names."""
    frames = []
    for line in open(path, errors="replace"):
        if not line.strip():
            if frames:
                yield "\n".join(frames)
            frames = []
        elif line.startswith((" ", "\t")):
            frames.append(line.strip())
        else:
            frames = []
    if frames:
        yield "\n".join(frames)


def main():
    bench = open(sys.argv[2]).read()
    m = re.search(r"end-to-end (.*): ([\d.]+) frames/s \(atmosphere ([\d.]+) ms, WFS ([\d.]+) ms, "
                  r"reconstruction ([\d.]+) ms, science ([\d.]+) ms", bench)
    label, fps = m.group(1), float(m.group(2))
    frame_ms = 1e3 / fps
    counts = [0] * len(PARTS)
    loop = total = 0
    for st in stacks(sys.argv[1]):
        total += 1
        if "control::frame::run" not in st:
            continue
        loop += 1
        for i, (_, _, names) in enumerate(PARTS):
            if any(n in st for n in names):
                counts[i] += 1
    print(f"{label}: {fps:.0f} frames/s, {frame_ms:.2f} ms per frame; {loop} of {total} samples "
          f"in the loop")
    print("stage times (bench): atmosphere {} ms, WFS {} ms, reconstruction {} ms, science {} ms"
          .format(*m.groups()[2:]))
    print(f"{'stage':<15} {'part':<46} {'ms/frame':>9} {'% frame':>8}")
    top = 0
    for (stage, part, _), c in zip(PARTS, counts):
        if c == 0:
            continue
        if not part.startswith(" "):
            top += c
        print(f"{stage:<15} {part:<46} {c / loop * frame_ms:>9.3f} {100 * c / loop:>7.1f}%")
    rest = 1 - top / loop
    print(f"{'':<15} {'elsewhere in the loop':<46} {rest * frame_ms:>9.3f} {100 * rest:>7.1f}%")


main()
