//! The generated default fish controller and its C ABI layer, built as a static library
//! (`libtsov_fish.a`) for C programs: `include/tsov_robotic_fish_default.h` declares it.
//!
//! Nothing here but the two generated files: the controller module `robotic_fish_default`
//! and its C layer `robotic_fish_default_capi`, side by side at the crate root (the layer
//! refers to the module as `super::robotic_fish_default`).
//!
//! On a bare-metal target the crate is `no_std` and needs a panic handler. None of the
//! code can panic by design (see the layer's documentation), so the handler is unreachable;
//! if it ever ran it would execute a permanently undefined instruction, which lands in the
//! firmware's HardFault handler rather than returning into C.
#![cfg_attr(target_os = "none", no_std)]

include!(concat!(env!("OUT_DIR"), "/robotic_fish_default.rs"));
include!(concat!(env!("OUT_DIR"), "/robotic_fish_default_capi.rs"));

#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    cortex_m::asm::udf()
}
