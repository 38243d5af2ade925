//! Interleaved timing on one machine whose speed drifts: libFTR (C, FFTW; through its C API),
//! fourier-ao-core as of an old commit, and the current one, on the same frame — scatter/slope
//! management, edge correction, periodic condition, forward transforms, filter, inverse. Each
//! round times every implementation on 40 frames (median) in turn; the report gives, per
//! implementation, the median and minimum of the round medians and the median of its per-round
//! ratio to the first. "transforms only" is the current frame's row FFTs and transposes alone (the
//! bench's `transform_us`), "rustfft rows only" the row transforms alone of the edge frame's
//! unpruned passes (the floor of its FFT work). `profile edge|g2f32|g2c64` runs one frame for 4 s (for `perf record`);
//! `ab g2f32|edge|g2c64 [PAIRS]` times old and new frame by frame (an A/B of a change); `ab null-old|null-new`
//! times two reconstructors of the same core against each other (what placement in memory alone
//! does: an A/B between two instances is only as good as this); `place [STEP] [COUNT]` times
//! COUNT reconstructors built after heap pads of 0, STEP, 2·STEP… bytes, each alone.
//! Built and run by `run.sh` (not part of the workspace or CI).
use ndarray::Array2;
use std::time::Instant;

#[repr(C)]
struct Opaque {
    _p: [u8; 0],
}
unsafe extern "C" {
    fn ftr_plan_reconstructor(
        ny: i32,
        nx: i32,
        sx: *mut f64,
        sy: *mut f64,
        est: *mut f64,
    ) -> *mut Opaque;
    fn ftr_set_filter(p: *mut Opaque, gx: *const [f64; 2], gy: *const [f64; 2]);
    fn ftr_reconstruct_with_callback(p: *mut Opaque, cb: *const u8, data: *mut u8);
    fn slope_management_plan(ny: i32, nx: i32, ap: *const i32) -> *mut Opaque;
    fn slope_management_execute(p: *mut Opaque, sy: *mut f64, sx: *mut f64);
}

fn med(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}
fn time(frames: usize, f: &mut dyn FnMut()) -> f64 {
    for _ in 0..5 {
        f();
    }
    let mut v: Vec<f64> = (0..frames)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    med(&mut v)
}

macro_rules! frame {
    (new, $r:ident, $sx:ident, $sy:ident, $s:ident, $out:ident) => {
        Box::new(move || $r.reconstruct_valid_points(&$sx, &$sy, &mut $s, &mut $out))
            as Box<dyn FnMut()>
    };
    (old, $r:ident, $sx:ident, $sy:ident, $s:ident, $out:ident) => {{
        #[cfg(old_valid_points)]
        let f = Box::new(move || $r.reconstruct_valid_points(&$sx, &$sy, &mut $s, &mut $out));
        #[cfg(not(old_valid_points))]
        let f = Box::new(move || {
            $r.reconstruct(&$sx, &$sy, &mut $s);
            $r.phase_valid_points(&mut $s, &mut $out);
        });
        f as Box<dyn FnMut()>
    }};
}
macro_rules! ours {
    ($krate:ident, $T:ty, $nl:expr, $w:expr, $ext:expr, $periodic:expr) => {{
        use $krate::reconstruct::*;
        let (nl, w) = ($nl, $w);
        let grid = ReconGrid::new(nl, w, 0.2).unwrap();
        let valid = mask(nl);
        let model = ShackHartmannModel {
            samples_per_lenslet: 6,
        };
        let r = FourierReconstructor::<$T>::new(
            &grid,
            &valid,
            &model,
            &FourierConfig {
                extension: $ext,
                periodic: $periodic,
                ..Default::default()
            },
        )
        .unwrap();
        let mut s = r.make_scratch();
        let sx: Vec<$T> = (0..nl * nl)
            .map(|k| (((k * 7919) % 1000) as f64 / 1000.0 - 0.5) as $T)
            .collect();
        let sy: Vec<$T> = (0..nl * nl)
            .map(|k| (((k * 104729) % 1000) as f64 / 1000.0 - 0.5) as $T)
            .collect();
        let mut out = vec![0.0 as $T; r.n_valid()];
        frame!($krate, r, sx, sy, s, out)
    }};
}

fn mask(nl: usize) -> Array2<bool> {
    let c = nl as f64 / 2.0;
    Array2::from_shape_fn((nl, nl), |(i, j)| {
        let (x, y) = (j as f64 + 0.5 - c, i as f64 + 0.5 - c);
        (x * x + y * y).sqrt() <= c
    })
}

fn libftr(nl: usize, w: usize) -> Box<dyn FnMut()> {
    let n = nl + 2 * w;
    let valid = mask(nl);
    let mut ap = vec![0i32; n * n];
    for ((i, j), &v) in valid.indexed_iter() {
        if v {
            ap[(i + w) * n + j + w] = 1;
        }
    }
    let mut sx = vec![0.0f64; n * n];
    let mut sy = sx.clone();
    let mut est = sx.clone();
    for k in 0..n * n {
        if ap[k] == 1 {
            sx[k] = ((k * 7919) % 1000) as f64 / 1000.0 - 0.5;
            sy[k] = ((k * 104729) % 1000) as f64 / 1000.0 - 0.5;
        }
    }
    let g: Vec<[f64; 2]> = (0..n * n).map(|k| [1.0 + (k % 7) as f64, 0.5]).collect();
    let (p, m) = unsafe {
        let p = ftr_plan_reconstructor(
            n as i32,
            n as i32,
            sx.as_mut_ptr(),
            sy.as_mut_ptr(),
            est.as_mut_ptr(),
        );
        ftr_set_filter(p, g.as_ptr(), g.as_ptr());
        (p, slope_management_plan(n as i32, n as i32, ap.as_ptr()))
    };
    let keep = ap;
    Box::new(move || unsafe {
        let _ = &keep;
        let _ = &est;
        slope_management_execute(m, sy.as_mut_ptr(), sx.as_mut_ptr());
        ftr_reconstruct_with_callback(p, std::ptr::null(), std::ptr::null_mut());
    })
}

/// The transforms alone (row FFTs and transposes) of the current core's frame, on a scratch of
/// zeros (`FourierReconstructor::frame_transforms`, the bench's `transform_us`).
fn transforms_only<T: new::fft::Real>(
    nl: usize,
    w: usize,
    ext: new::reconstruct::Extension,
    periodic: bool,
) -> Box<dyn FnMut()> {
    use new::reconstruct::*;
    let grid = ReconGrid::new(nl, w, 0.2).unwrap();
    let model = ShackHartmannModel {
        samples_per_lenslet: 6,
    };
    let config = FourierConfig {
        extension: ext,
        periodic,
        ..Default::default()
    };
    let r = FourierReconstructor::<T>::new(&grid, &mask(nl), &model, &config).unwrap();
    let mut s = r.make_scratch();
    Box::new(move || r.frame_transforms(&mut s))
}

/// A floor under the f32 Gerchberg-2 real-iterate frame at 40×40: the frame's own transforms
/// (the same row FFTs, in-place transposes and half-plane inverse, on the same row counts) with
/// every other pass replaced by the least a correct pass must do — the slopes written into the
/// packed plane once; per projector and for the final filter two complex additions per cell
/// reading the two coefficient planes, no product (a correct mirror filter needs two complex
/// products and the mirror cell besides); the measured slopes re-inserted; the half plane's row pairs copied; the valid corners
/// read — each one streaming loop compiled for AVX2. With `transforms_only` it times only the
/// transforms of the same sequence. (Not the frame's results: a measure of what the rest costs
/// at the least.)
fn floor_frame(transforms_only: bool) -> Box<dyn FnMut()> {
    use num_complex::Complex;
    let (nl, w) = (40usize, 4usize);
    let n = nl + 2 * w;
    let (h, valid) = (n / 2 + 1, mask(nl));
    // Grid cells of the valid lenslets (the slopes' cells) and the rows holding them.
    let cells: Vec<(usize, usize)> = valid
        .indexed_iter()
        .filter(|(_, v)| **v)
        .map(|((i, j), _)| (i * nl + j, (i + w) * n + j + w))
        .collect();
    // As runs (slope index, grid index, length), the way the reconstructor copies them.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    for &(k, g) in &cells {
        match runs.last_mut() {
            Some((k0, g0, len)) if *k0 + *len == k && *g0 + *len == g => *len += 1,
            _ => runs.push((k, g, 1)),
        }
    }
    let rows = [w..w + nl];
    let n_pairs = (nl + 1).div_ceil(2);
    let fft = new::fft::Fft2::<f32>::new(n, &mut rustfft::FftPlanner::new());
    let inverse = rustfft::FftPlanner::<f32>::new().plan_fft_inverse(n);
    let mut fs = fft.make_scratch();
    let zero = Complex::new(0.0f32, 0.0);
    let coefficient = |k: usize| Complex::new(1e-3 * (k % 7) as f32, 1e-3 * (k % 5) as f32);
    let (a, b): (Vec<_>, Vec<_>) = (0..n * n)
        .map(|k| (coefficient(k), coefficient(k + 3)))
        .unzip();
    let (a, b) = (
        new::aligned::AlignedVec::from_slice(&a),
        new::aligned::AlignedVec::from_slice(&b),
    );
    // Cache-line aligned, as the reconstructor's planes.
    let plane = |len: usize| new::aligned::AlignedVec::filled(zero, len);
    let (mut z, mut half, mut pairs) = (plane(n * n), plane(h * n), plane(n_pairs * n));
    let sx: Vec<f32> = (0..nl * nl)
        .map(|k| ((k * 7919) % 1000) as f32 / 1000.0 - 0.5)
        .collect();
    let sy: Vec<f32> = (0..nl * nl)
        .map(|k| ((k * 104729) % 1000) as f32 / 1000.0 - 0.5)
        .collect();
    let mut out = vec![0.0f32; cells.len()];
    // The reconstructor's order (the same transform cost as natural order).
    let order = new::fft::RowOrder::Mirror;
    Box::new(move || {
        new::simd::avx2(
            #[inline(always)]
            || {
                let rest = !transforms_only;
                let insert = |z: &mut [Complex<f32>]| {
                    for &(k, g, len) in &runs {
                        let (x, y) = (&sx[k..k + len], &sy[k..k + len]);
                        for ((z, &x), &y) in z[g..g + len].iter_mut().zip(x).zip(y) {
                            *z = Complex::new(x, y);
                        }
                    }
                };
                if rest {
                    z.fill(zero);
                    insert(&mut z);
                }
                for it in 0..2 {
                    let all = [0..n];
                    fft.forward_transposed_rows_in_place(
                        &mut z,
                        &mut fs,
                        if it == 0 { &rows } else { &all },
                        order,
                    );
                    if rest {
                        for ((z, a), b) in z.iter_mut().zip(a.iter()).zip(b.iter()) {
                            *z = *z + *a + *b;
                        }
                    }
                    fft.inverse_transposed_in_place(&mut z, &mut fs, order);
                    if rest {
                        insert(&mut z);
                    }
                }
                fft.forward_transposed_rows_in_place(&mut z, &mut fs, &[0..n], order);
                if rest {
                    for (((d, z), a), b) in
                        half.iter_mut().zip(z.iter()).zip(a.iter()).zip(b.iter())
                    {
                        *d = *z + *a + *b;
                    }
                }
                inverse.process(&mut half);
                if rest {
                    for (j, pair) in pairs.chunks_exact_mut(n).enumerate() {
                        pair.copy_from_slice(&half[(j % h) * n..(j % h) * n + n]);
                    }
                }
                inverse.process(&mut pairs);
                if rest {
                    let mut o = 0;
                    for &(_, g, len) in &runs {
                        let g = g % (n_pairs * n - len);
                        for (o, z) in out[o..o + len].iter_mut().zip(&pairs[g..g + len]) {
                            *o = z.re;
                        }
                        o += len;
                    }
                }
            },
        )
    })
}

/// The row transforms alone of our edge frame: 2n forward (the packed 2-D transform) and
/// (n/2 + 1) + ⌈rows/2⌉ inverse (the half-plane inverse), no other work.
fn fft_floor(nl: usize, w: usize) -> Box<dyn FnMut()> {
    use num_complex::Complex;
    let n = nl + 2 * w;
    let mut p = rustfft::FftPlanner::<f64>::new();
    let (f, i) = (p.plan_fft_forward(n), p.plan_fft_inverse(n));
    let z = Complex::new(0.001, 0.002);
    let mut a = vec![z; n * n];
    let mut sc = vec![z; f.get_inplace_scratch_len().max(i.get_inplace_scratch_len())];
    let inv_rows = n / 2 + 1 + (nl + 1).div_ceil(2);
    Box::new(move || {
        f.process_with_scratch(&mut a, &mut sc);
        f.process_with_scratch(&mut a, &mut sc);
        i.process_with_scratch(&mut a[..inv_rows * n], &mut sc);
        a.iter_mut().take(n).for_each(|v| *v = z);
    })
}

fn compare(title: &str, mut impls: Vec<(&str, Box<dyn FnMut()>)>, rounds: usize, frames: usize) {
    let k = impls.len();
    let mut t = vec![Vec::new(); k];
    let mut ratio = vec![Vec::new(); k];
    for _ in 0..rounds {
        let m: Vec<f64> = impls
            .iter_mut()
            .map(|(_, f)| time(frames, f.as_mut()))
            .collect();
        for i in 0..k {
            t[i].push(m[i]);
            ratio[i].push(m[i] / m[0]);
        }
    }
    println!("== {title}");
    for i in 0..k {
        let (mut a, mut r) = (t[i].clone(), ratio[i].clone());
        let min = a.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "  {:<24} median {:8.2} µs  min {:8.2} µs  ratio to {} {:.3}",
            impls[i].0,
            med(&mut a),
            min,
            impls[0].0,
            med(&mut r)
        );
    }
}

/// The Gerchberg-2 extension with iterate `$iterate` (`Real`, or `Complex`: the simulations'
/// default) in core `$krate` (`old` or `new`).
macro_rules! g2 {
    ($krate:ident, $iterate:ident) => {
        $krate::reconstruct::Extension::Gerchberg {
            iterations: 2,
            iterate: $krate::reconstruct::GerchbergIterate::$iterate,
        }
    };
}

/// Old against new frame by frame: pair `i` times one frame of each (the order alternating), so a
/// drift of the machine's speed on any time scale longer than a frame hits both alike; reports the
/// median of each and the median of the per-pair ratio new ÷ old.
fn frame_by_frame(which: &str, pairs: usize) {
    let (mut a, mut b): (Box<dyn FnMut()>, Box<dyn FnMut()>) = match which {
        "g2c64" => (
            ours!(old, f64, 40, 4, g2!(old, Complex), false),
            ours!(new, f64, 40, 4, g2!(new, Complex), false),
        ),
        "null-old" => (
            ours!(old, f32, 40, 4, g2!(old, Real), false),
            ours!(old, f32, 40, 4, g2!(old, Real), false),
        ),
        "null-new" => (
            ours!(new, f32, 40, 4, g2!(new, Real), false),
            ours!(new, f32, 40, 4, g2!(new, Real), false),
        ),
        "g2f32" => (
            ours!(old, f32, 40, 4, g2!(old, Real), false),
            ours!(new, f32, 40, 4, g2!(new, Real), false),
        ),
        _ => (
            ours!(old, f64, 40, 4, old::reconstruct::Extension::Edge, true),
            ours!(new, f64, 40, 4, new::reconstruct::Extension::Edge, true),
        ),
    };
    for _ in 0..200 {
        a();
        b();
    }
    let (mut ta, mut tb, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    let timed = |f: &mut Box<dyn FnMut()>| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e6
    };
    for i in 0..pairs {
        let (x, y) = if i % 2 == 0 {
            let x = timed(&mut a);
            (x, timed(&mut b))
        } else {
            let y = timed(&mut b);
            (timed(&mut a), y)
        };
        ta.push(x);
        tb.push(y);
        ratio.push(y / x);
    }
    println!(
        "{which}, {pairs} pairs: old median {:.2} µs, new median {:.2} µs, median ratio new/old {:.3}",
        med(&mut ta),
        med(&mut tb),
        med(&mut ratio)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(|s| s.as_str()) == Some("place") {
        // COUNT reconstructors of the f32 Gerchberg-2 frame, each built after a heap pad STEP
        // bytes longer than the last, each timed alone (the median of 500 frames after 5, six rounds): what
        // placement in memory alone does to one code.
        let step: usize = args.get(2).map_or(256, |s| s.parse().unwrap());
        let count: usize = args.get(3).map_or(17, |s| s.parse().unwrap());
        let mut pads = Vec::new();
        let mut frames = Vec::new();
        for d in 0..count {
            pads.push(vec![1u8; d * step + 16]);
            frames.push(ours!(new, f32, 40, 4, g2!(new, Real), false));
        }
        let mut t: Vec<Vec<f64>> = vec![Vec::new(); count];
        for _ in 0..6 {
            for (i, f) in frames.iter_mut().enumerate() {
                t[i].push(time(500, f.as_mut()));
            }
        }
        for (d, t) in t.iter_mut().enumerate() {
            println!("pad {:6} B: median {:.2} µs", d * step, med(t));
        }
        drop(pads);
        return;
    }
    if args.get(1).map(|s| s.as_str()) == Some("ab") {
        let pairs = args.get(3).map_or(20000, |s| s.parse().unwrap());
        return frame_by_frame(args.get(2).map_or("g2f32", |s| s.as_str()), pairs);
    }
    if args.get(1).map(|s| s.as_str()) == Some("profile") {
        // Built here, outside the macro (whose glob import would shadow the name).
        let edge = new::reconstruct::Extension::Edge;
        let mut f = match args[2].as_str() {
            "g2f32" => ours!(new, f32, 40, 4, g2!(new, Real), false),
            "g2c64" => ours!(new, f64, 40, 4, g2!(new, Complex), false),
            _ => ours!(new, f64, 40, 4, edge, true),
        };
        let t = Instant::now();
        while t.elapsed().as_secs_f64() < 4.0 {
            for _ in 0..100 {
                f();
            }
        }
        return;
    }
    let rounds: usize = args.get(1).map_or(30, |s| s.parse().unwrap());
    let edge_new = || new::reconstruct::Extension::Edge;
    let edge_old = || old::reconstruct::Extension::Edge;
    for &(nl, w) in &[(40usize, 4usize), (80, 4)] {
        compare(
            &format!("{nl}x{nl} edge f64 (N={})", nl + 2 * w),
            vec![
                ("libFTR", libftr(nl, w)),
                ("old", ours!(old, f64, nl, w, edge_old(), true)),
                ("new", ours!(new, f64, nl, w, edge_new(), true)),
                (
                    "new, transforms only",
                    transforms_only::<f64>(nl, w, edge_new(), true),
                ),
                ("rustfft rows only", fft_floor(nl, w)),
            ],
            rounds,
            40,
        );
    }
    compare(
        "40x40 gerchberg-2 real f32 (N=48)",
        vec![
            ("old", ours!(old, f32, 40, 4, g2!(old, Real), false)),
            ("new", ours!(new, f32, 40, 4, g2!(new, Real), false)),
            (
                "new, transforms only",
                transforms_only::<f32>(40, 4, g2!(new, Real), false),
            ),
            ("floor", floor_frame(false)),
            ("floor, transforms only", floor_frame(true)),
        ],
        rounds,
        40,
    );
    compare(
        "40x40 gerchberg-2 complex f64 (N=48)",
        vec![
            ("old", ours!(old, f64, 40, 4, g2!(old, Complex), false)),
            ("new", ours!(new, f64, 40, 4, g2!(new, Complex), false)),
        ],
        rounds,
        40,
    );
}
