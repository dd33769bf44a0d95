//! Links the `inshape` binary position-dependent on Linux.
//!
//! A position-independent executable has every pointer in its read-only data
//! relocated by the dynamic loader at start (about 10 500 relocations, 150 kB
//! of pages written before `main`), which was a third of a small design's
//! process time; a position-dependent one has them resolved by the linker.
//! The Python extension and the library are not affected. A static build
//! (`crt-static`, musl's default) stays a static-pie: `-no-pie` beside
//! rustc's `-static-pie` would give a binary that crashes at start. What
//! the executable's image loses in address randomisation, and why the
//! project keeps it so: docs/performance.md, "Process start-up".

fn main() {
    let linux = std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux");
    let features = std::env::var("CARGO_CFG_TARGET_FEATURE").unwrap_or_default();
    let static_crt = features.split(',').any(|f| f == "crt-static");
    if linux && !static_crt {
        println!("cargo:rustc-link-arg-bin=inshape=-no-pie");
    }
}
