#![doc = include_str!("../README.md")]
{%- if i.c.is_some() %}
// Hosted builds link std (its panic runtime); bare metal has the handler below.
#![cfg_attr(target_os = "none", no_std)]
// The C layer's pointer handling is `unsafe`, each block with its reason; nothing else is.
#![deny(unsafe_code)]
{%- else %}
#![no_std]
#![forbid(unsafe_code)]
{%- endif %}

include!("{{ i.model }}.rs");
{%- if i.c.is_some() %}
include!("{{ i.model }}_capi.rs");
{%- endif %}

/// Every item of the generated module, at the crate root.
pub use {{ i.model }}::*;
{%- if i.c.is_some() %}

/// The panic handler of bare-metal builds: unreachable by design (the controller and its C
/// layer never panic); were it reached, the core would spin here until a watchdog resets it.
#[cfg(all(target_os = "none", feature = "panic-handler"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
{%- endif %}
