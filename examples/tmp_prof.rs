use fourier_ao::bench::bench_fourier;
use fourier_ao::reconstruct::Extension;
use fourier_ao::reconstruct::extension::GerchbergIterate;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let nl: usize = a[1].parse().unwrap();
    let w: usize = a[2].parse().unwrap();
    let it: usize = a[3].parse().unwrap();
    let f32p = a[4] == "f32";
    let frames: usize = a[5].parse().unwrap();
    let gi = if a[6] == "real" {
        GerchbergIterate::Real
    } else {
        GerchbergIterate::Complex
    };
    let r = if f32p {
        bench_fourier::<f32>(
            nl,
            w,
            Extension::Gerchberg { iterations: it },
            false,
            gi,
            frames,
        )
    } else {
        bench_fourier::<f64>(
            nl,
            w,
            Extension::Gerchberg { iterations: it },
            false,
            gi,
            frames,
        )
    };
    println!("{} us", r.us_per_frame);
}
