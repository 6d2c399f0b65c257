//! Compiles the default fish spec into the controller module and its C front, with the build
//! API (`tsov_build::Builder::c_api`).
//!
//! Outputs, in `OUT_DIR`: `robotic_fish_default.rs` (the controller, with the kernel choices
//! of the firmware in `examples/embedded`: no fused RK4 kernel and no symbolic output
//! Hessians, so that the C library runs exactly the code whose transcript that firmware
//! checks) and `robotic_fish_default_capi.rs` (the C ABI layer); the headers `tsov.h` and
//! `tsov_robotic_fish_default.h` also go to `include/` next to this file, where `main.c`, the
//! Makefile and CMakeLists.txt find them (written only when their text changed).
fn main() {
    tsov_build::Builder::new()
        .spec("../../fish/specs/robotic_fish_default.nmpc")
        // Named from the repository root in the generated files.
        .names_relative_to("../..")
        .compact_rk4(true)
        .row_hessians(false)
        .c_api(true)
        .c_header_dir("include")
        // One controller's memory budget: TSOV_ROBOTIC_FISH_DEFAULT_MAX_SIZE.
        .c_max_size(16384)
        .compile();
}
