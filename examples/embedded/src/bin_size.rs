//! `fish-m4-size`: the least firmware that embeds the generated default fish controller
//! (`Controller::new`, `set_target`, `step` on opaque measurements), so that its `.text` is
//! what the controller costs in flash, without the transcript's formatting and semihosting.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

#[cfg(target_os = "none")]
mod firmware {
    use core::hint::black_box;

    use cortex_m_rt::entry;

    #[entry]
    fn main() -> ! {
        let Ok(mut ctl) = tsov_embedded::controller() else {
            cortex_m::asm::udf()
        };
        let target = black_box([4.0, 0.0]);
        let _ = ctl.set_target(&[target[0], target[1]]);
        loop {
            // Opaque measurements: the compiler must keep every path of `step`.
            let x: [f64; 6] = black_box([0.0; 6]);
            let _ = black_box(ctl.step(&x));
        }
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        cortex_m::asm::udf()
    }
}

#[cfg(not(target_os = "none"))]
fn main() {}
