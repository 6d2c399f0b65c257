//! `fish-m4`: the generated default fish controller flying the paper's targets, as firmware for
//! a Cortex-M4F (`thumbv7em-none-eabihf`, run under QEMU `mps2-an386`) or on the host.
//!
//! Both print the same transcript (`tsov_embedded::write_step` lines); the firmware adds `#`
//! lines with the instructions each `Controller::step` took, read from SysTick while QEMU runs
//! with `-icount shift=0` (one virtual nanosecond per executed instruction, SysTick at the
//! board's 25 MHz, so one tick is 40 instructions; the first `#` line checks that factor on a
//! loop of known length). `embedded/check.sh` drops the `#` lines and compares the rest.
//!
//! After the converged flights (`Controller::step`) the same targets are flown under the
//! real-time policy (`tsov_embedded::fly_realtime`, 2 preparation iterations): a `realtime`
//! line, then its steps, with `#` lines for the instructions per `Controller::prepare` and per
//! `Controller::feedback`.
//!
//! Built for the target's default CPU (Cortex-M4F, single-precision FPU) every `f64` operation
//! is a software routine; built with `-C target-cpu=cortex-m7` (double-precision FPU, QEMU
//! `mps2-an500`) it is one instruction. The transcript is the same in both cases.
#![cfg_attr(target_os = "none", no_std)]
#![cfg_attr(target_os = "none", no_main)]

/// Control steps flown per target (s).
const STEPS: usize = 100;
/// How many of the paper's targets are flown (the first ones of `PAPER_TARGETS`).
const TARGETS: usize = 8;

#[cfg(target_os = "none")]
mod firmware {
    use core::fmt::Write;
    use core::sync::atomic::{AtomicU32, Ordering};

    use cortex_m::peripheral::SYST;
    use cortex_m::peripheral::syst::SystClkSource;
    use cortex_m_rt::{entry, exception};
    use cortex_m_semihosting::{debug, hio};
    use tsov_embedded::{
        PAPER_TARGETS, REALTIME_ITERATIONS, fly, fly_realtime, write_end, write_step,
    };

    /// SysTick reload: the full 24-bit range.
    const RELOAD: u32 = 0x00FF_FFFF;
    /// Instructions per SysTick tick under `-icount shift=0` (1 ns each, 25 MHz clock).
    const INSTRUCTIONS_PER_TICK: u64 = 40;
    static WRAPS: AtomicU32 = AtomicU32::new(0);

    #[exception]
    fn SysTick() {
        WRAPS.fetch_add(1, Ordering::Relaxed);
    }

    /// Monotonic tick count: wraps × 2^24 + elapsed ticks of the current period; read twice
    /// so a wrap between the two reads cannot go unseen.
    fn ticks() -> u64 {
        loop {
            let w = WRAPS.load(Ordering::Relaxed);
            let v = SYST::get_current();
            if WRAPS.load(Ordering::Relaxed) == w {
                return u64::from(w) * (u64::from(RELOAD) + 1) + u64::from(RELOAD - v);
            }
        }
    }

    #[entry]
    fn main() -> ! {
        let Some(mut p) = cortex_m::Peripherals::take() else {
            halt(debug::EXIT_FAILURE)
        };
        p.SYST.set_clock_source(SystClkSource::Core);
        p.SYST.set_reload(RELOAD);
        p.SYST.clear_current();
        p.SYST.enable_interrupt();
        p.SYST.enable_counter();
        // After `clear_current` the counter reads 0 until its first reload, which raises no
        // interrupt: wait for it so that `ticks` never runs backwards.
        while SYST::get_current() == 0 {}

        let Ok(mut out) = hio::hstdout() else {
            halt(debug::EXIT_FAILURE)
        };
        // Calibration of the tick-to-instruction factor: `asm::delay(n)` (cortex-m 0.7.10) is a
        // two-instruction loop of n + 1 iterations, so it should read as about 2n instructions.
        let t0 = ticks();
        cortex_m::asm::delay(10_000_000);
        let cal = (ticks() - t0) * INSTRUCTIONS_PER_TICK;
        let _ = writeln!(
            out,
            "# calibration: asm::delay(10000000) read as {cal} instructions"
        );
        let size = core::mem::size_of::<tsov_generated::robotic_fish_default::Controller>();
        let _ = writeln!(
            out,
            "# target thumbv7em-none-eabihf, size_of::<Controller>() = {size} B"
        );
        let mut ok = true;
        const SLOTS: usize = super::STEPS * super::TARGETS;
        let mut all: [u64; SLOTS] = [0; SLOTS];
        let mut n = 0;
        for target in PAPER_TARGETS.iter().take(super::TARGETS) {
            let end = fly(*target, super::STEPS, ticks, |r| {
                let _ = write_step(&mut out, r);
                if let Some(slot) = all.get_mut(n) {
                    *slot = r.ticks * INSTRUCTIONS_PER_TICK;
                    n += 1;
                }
            });
            match end {
                Some(x) => {
                    let _ = write_end(&mut out, *target, &x);
                }
                None => ok = false,
            }
        }
        report(&mut out, "Controller::step", &mut all[..n]);

        let _ = writeln!(out, "realtime {REALTIME_ITERATIONS}");
        let mut prep: [u64; SLOTS] = [0; SLOTS];
        let mut feed: [u64; SLOTS] = [0; SLOTS];
        let (mut np, mut nf) = (0, 0);
        for target in PAPER_TARGETS.iter().take(super::TARGETS) {
            let end = fly_realtime(*target, super::STEPS, ticks, |r| {
                let _ = write_step(&mut out, r);
                // The first feedback prepares itself: only the later ones are feedbacks alone.
                if r.k > 0 {
                    if let Some(slot) = prep.get_mut(np) {
                        *slot = r.prepare_ticks * INSTRUCTIONS_PER_TICK;
                        np += 1;
                    }
                    if let Some(slot) = feed.get_mut(nf) {
                        *slot = r.ticks * INSTRUCTIONS_PER_TICK;
                        nf += 1;
                    }
                }
            });
            match end {
                Some(x) => {
                    let _ = write_end(&mut out, *target, &x);
                }
                None => ok = false,
            }
        }
        report(&mut out, "Controller::prepare (realtime)", &mut prep[..np]);
        report(&mut out, "Controller::feedback (realtime)", &mut feed[..nf]);
        halt(if ok {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        })
    }

    /// The `#` line of the instruction counts `v` of `what`: median, p90, p99, max.
    fn report(out: &mut impl Write, what: &str, v: &mut [u64]) {
        v.sort_unstable();
        let pick = |q: usize| v.get((v.len().saturating_sub(1)) * q / 100).copied();
        let _ = writeln!(
            out,
            "# instructions per {what} over {} steps: median {:?} p90 {:?} p99 {:?} max {:?}",
            v.len(),
            pick(50),
            pick(90),
            pick(99),
            v.last()
        );
    }

    /// Ends the emulation with `status`; on a board without a debugger attached, where the
    /// semihosting call returns, the core stops on an undefined instruction.
    fn halt(status: debug::ExitStatus) -> ! {
        debug::exit(status);
        cortex_m::asm::udf()
    }

    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        halt(debug::EXIT_FAILURE)
    }
}

#[cfg(not(target_os = "none"))]
fn main() -> std::process::ExitCode {
    use std::fmt::Write as _;
    use tsov_embedded::{
        PAPER_TARGETS, REALTIME_ITERATIONS, fly, fly_realtime, write_end, write_step,
    };
    let mut out = String::new();
    let mut ok = true;
    for realtime in [false, true] {
        if realtime {
            let _ = writeln!(out, "realtime {REALTIME_ITERATIONS}");
        }
        for target in PAPER_TARGETS.iter().take(TARGETS) {
            let on_step = |r: &tsov_embedded::StepRecord| {
                let _ = write_step(&mut out, r);
            };
            let end = if realtime {
                fly_realtime(*target, STEPS, || 0, on_step)
            } else {
                fly(*target, STEPS, || 0, on_step)
            };
            match end {
                Some(x) => {
                    let _ = write_end(&mut out, *target, &x);
                }
                None => ok = false,
            }
        }
    }
    print!("{out}");
    if ok {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    }
}
