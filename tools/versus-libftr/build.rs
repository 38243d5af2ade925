//! Links libFTR (static, built by `run.sh` into `$LIBFTR_LIB`) and FFTW.
fn main() {
    let lib =
        std::env::var("LIBFTR_LIB").expect("LIBFTR_LIB: the folder holding libftr.a (see run.sh)");
    println!("cargo:rerun-if-env-changed=LIBFTR_LIB");
    println!("cargo:rustc-link-search=native={lib}");
    println!("cargo:rustc-link-lib=static=ftr");
    println!("cargo:rustc-link-lib=dylib=fftw3");
    println!("cargo:rustc-link-lib=dylib=fftw3_threads");
    // Whether the old core has `reconstruct_valid_points` (run.sh looks): else its frame is
    // `reconstruct` + `phase_valid_points`.
    println!("cargo:rustc-check-cfg=cfg(old_valid_points)");
    println!("cargo:rerun-if-env-changed=OLD_VALID_POINTS");
    if std::env::var("OLD_VALID_POINTS").is_ok_and(|v| v == "1") {
        println!("cargo:rustc-cfg=old_valid_points");
    }
}
