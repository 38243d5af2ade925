//! Links libFTR (static, built by `run.sh` into `$LIBFTR_LIB`) and FFTW.
fn main() {
    let lib = std::env::var("LIBFTR_LIB").expect("LIBFTR_LIB: the folder holding libftr.a (see run.sh)");
    println!("cargo:rerun-if-env-changed=LIBFTR_LIB");
    println!("cargo:rustc-link-search=native={lib}");
    println!("cargo:rustc-link-lib=static=ftr");
    println!("cargo:rustc-link-lib=dylib=fftw3");
    println!("cargo:rustc-link-lib=dylib=fftw3_threads");
}
