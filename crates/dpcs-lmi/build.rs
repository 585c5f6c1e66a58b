//! Links the system OpenBLAS (Debian's `libopenblas-dev`), whose BLAS and LAPACK symbols
//! Clarabel's PSD cone calls: its `sdp` feature declares them and leaves the library to us, and
//! `session.rs` calls `openblas_set_num_threads`. `openblas-src` with its `system` feature linked
//! the same library but compiled an HTTP and TLS stack (ureq, rustls, ring) for a source download
//! it never makes here.

fn main() {
    println!("cargo:rustc-link-lib=dylib=openblas");
}
