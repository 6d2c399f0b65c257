//! Elementary functions for the generated kernels, where libm's call structure costs more
//! than the arithmetic.
//!
//! [`sincos`] is libm's `sincos` (FreeBSD msun `s_sin.c`, `k_sin.c`, `k_cos.c`,
//! `e_rem_pio2.c`; Copyright (C) 1993 by Sun Microsystems, Inc., freely redistributable
//! with this notice) rewritten so that the whole computation for `|x| < 2^20 π/2` inlines
//! into the caller: the same operations in the same order, hence the same bits, without
//! the three out-of-line calls and the tuple returns through memory that cost about as much
//! as the polynomials (callgrind: ~92 instructions per libm call in the fish's RK4 kernel).
//! Larger arguments, which need the multi-word Payne–Hanek reduction, and NaN/±∞ go to
//! libm itself. Being bit-identical to libm keeps every closed loop and every embedded
//! transcript unchanged.

/// 53 bits of 2/π.
const INV_PIO2: f64 = f64::from_bits(0x3fe45f30_6dc9c883); // 6.36619772367581382433e-1
/// The first 33 bits of π/2.
const PIO2_1: f64 = f64::from_bits(0x3ff921fb_54400000); // 1.57079632673412561417e0
/// π/2 − `PIO2_1`.
const PIO2_1T: f64 = f64::from_bits(0x3dd0b461_1a626331); // 6.07710050650619224932e-11
/// The second 33 bits of π/2.
const PIO2_2: f64 = f64::from_bits(0x3dd0b461_1a600000); // 6.07710050630396597660e-11
/// π/2 − (`PIO2_1` + `PIO2_2`).
const PIO2_2T: f64 = f64::from_bits(0x3ba3198a_2e037073); // 2.02226624879595063154e-21
/// The third 33 bits of π/2.
const PIO2_3: f64 = f64::from_bits(0x3ba3198a_2e000000); // 2.02226624871116645580e-21
/// π/2 − (`PIO2_1` + `PIO2_2` + `PIO2_3`).
const PIO2_3T: f64 = f64::from_bits(0x397b839a_252049c1); // 8.47842766036889956997e-32
/// 1.5 / ε: adding it rounds to an integer (round to nearest).
const TO_INT: f64 = 1.5 / f64::EPSILON;

const S1: f64 = f64::from_bits(0xbfc55555_55555549); // -1.66666666666666324348e-1
const S2: f64 = f64::from_bits(0x3f811111_1110f8a6); // 8.33333333332248946124e-3
const S3: f64 = f64::from_bits(0xbf2a01a0_19c161d5); // -1.98412698298579493134e-4
const S4: f64 = f64::from_bits(0x3ec71de3_57b1fe7d); // 2.75573137070700676789e-6
const S5: f64 = f64::from_bits(0xbe5ae5e6_8a2b9ceb); // -2.50507602534068634195e-8
const S6: f64 = f64::from_bits(0x3de5d93a_5acfd57c); // 1.58969099521155010221e-10

const C1: f64 = f64::from_bits(0x3fa55555_5555554c); // 4.16666666666666019037e-2
const C2: f64 = f64::from_bits(0xbf56c16c_16c15177); // -1.38888888888741095749e-3
const C3: f64 = f64::from_bits(0x3efa01a0_19cb1590); // 2.48015872894767294178e-5
const C4: f64 = f64::from_bits(0xbe927e4f_809c52ad); // -2.75573143513906633035e-7
const C5: f64 = f64::from_bits(0x3e21ee9e_bdb4b1c4); // 2.08757232129817482790e-9
const C6: f64 = f64::from_bits(0xbda8fae9_be8838d4); // -1.13596475577881948265e-11

/// libm's `__sin(x, y, iy)` on `[-π/4, π/4]`, `x + y` the reduced argument (`iy = 0`: `y`
/// is 0).
#[inline(always)]
fn k_sin(x: f64, y: f64, tail: bool) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// libm's `__cos(x, y)` on `[-π/4, π/4]`.
#[inline(always)]
fn k_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// libm's one-round reduction by `k π/2` for `|x| ≲ 9π/4` away from a multiple of π/2:
/// `(n, y0, y1)` with `x ≈ n π/2 + y0 + y1`.
#[inline(always)]
fn near(x: f64, negative: bool, k: f64) -> (i32, f64, f64) {
    let (big, tail) = (k * PIO2_1, k * PIO2_1T);
    if negative {
        let z = x + big;
        let y0 = z + tail;
        (-(k as i32), y0, (z - y0) + tail)
    } else {
        let z = x - big;
        let y0 = z - tail;
        (k as i32, y0, (z - y0) - tail)
    }
}

/// libm's Cody–Waite reduction for `|x| < 2^20 π/2` (one, two or three rounds as the
/// cancellation demands).
#[inline(always)]
fn medium(x: f64, ix: u32) -> (i32, f64, f64) {
    let f_n = (x * INV_PIO2 + TO_INT) - TO_INT;
    let n = f_n as i32;
    let mut r = x - f_n * PIO2_1;
    let mut w = f_n * PIO2_1T;
    let mut y0 = r - w;
    let ex = (ix >> 20) as i32;
    let ey = ((y0.to_bits() >> 52) & 0x7ff) as i32;
    if ex - ey > 16 {
        let t = r;
        w = f_n * PIO2_2;
        r = t - w;
        w = f_n * PIO2_2T - ((t - r) - w);
        y0 = r - w;
        let ey = ((y0.to_bits() >> 52) & 0x7ff) as i32;
        if ex - ey > 49 {
            let t = r;
            w = f_n * PIO2_3;
            r = t - w;
            w = f_n * PIO2_3T - ((t - r) - w);
            y0 = r - w;
        }
    }
    (n, y0, (r - y0) - w)
}

/// `(sin x, cos x)`, bit-identical to `libm::sincos(x)` for every `x` (the same algorithm,
/// inlined; see the module docs). `no_std`, allocation- and panic-free.
#[inline]
pub fn sincos(x: f64) -> (f64, f64) {
    let ix = ((x.to_bits() >> 32) as u32) & 0x7fff_ffff;
    if ix <= 0x3fe9_21fb {
        // |x| ≲ π/4: no reduction; below 2^-27 √2, sin x = x and cos x = 1 to rounding.
        if ix < 0x3e46_a09e {
            return (x, 1.0);
        }
        return (k_sin(x, 0.0, false), k_cos(x, 0.0));
    }
    if ix >= 0x4139_21fb {
        // |x| ≳ 2^20 π/2, NaN or ±∞: libm's multi-word reduction.
        return libm::sincos(x);
    }
    let negative = x.is_sign_negative();
    let (n, y0, y1) = if ix <= 0x400f_6a7a {
        // |x| ≲ 5π/4; near π/2 and π the one-round result cancels: medium.
        if (ix & 0xf_ffff) == 0x9_21fb {
            medium(x, ix)
        } else if ix <= 0x4002_d97c {
            near(x, negative, 1.0)
        } else {
            near(x, negative, 2.0)
        }
    } else if ix <= 0x401c_463b {
        // |x| ≲ 9π/4; near 3π/2 and 2π: medium.
        if ix <= 0x4015_fdbc {
            if ix == 0x4012_d97c {
                medium(x, ix)
            } else {
                near(x, negative, 3.0)
            }
        } else if ix == 0x4019_21fb {
            medium(x, ix)
        } else {
            near(x, negative, 4.0)
        }
    } else {
        medium(x, ix)
    };
    let s = k_sin(y0, y1, true);
    let c = k_cos(y0, y1);
    match n & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::sincos;

    /// Bit equality with libm (NaN: both NaN).
    fn same(x: f64) {
        let (s, c) = sincos(x);
        let (ls, lc) = libm::sincos(x);
        let eq = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        assert!(
            eq(s, ls) && eq(c, lc),
            "x = {x:e} ({:#x}): ({s:e}, {c:e}) vs libm ({ls:e}, {lc:e})",
            x.to_bits()
        );
    }

    /// A seeded xorshift64* stream (no dependency, reproducible).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn equals_libm_on_random_bit_patterns() {
        // Uniform over all f64 bit patterns: every exponent, both signs, subnormals, NaNs.
        let mut rng = Rng(0x5eed_0001);
        for _ in 0..200_000 {
            same(f64::from_bits(rng.next()));
        }
    }

    #[test]
    fn equals_libm_on_moderate_arguments() {
        // The range the kernels see (headings), densely, and up to the medium bound.
        let mut rng = Rng(0x5eed_0002);
        for _ in 0..200_000 {
            same((rng.unit() - 0.5) * 40.0);
        }
        for _ in 0..100_000 {
            same((rng.unit() - 0.5) * 2.0 * 1.7e6);
        }
        for _ in 0..50_000 {
            let e = (rng.unit() * 60.0) as i32 - 30;
            same((rng.unit() - 0.5) * libm::ldexp(1.0, e));
        }
    }

    #[test]
    fn equals_libm_on_hostile_arguments() {
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::from_bits(1),
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e22,
            -1e300,
            1.0e-9,
            1.49e-8,
            1.5e-8,
        ];
        for &x in &specials {
            same(x);
        }
        // Multiples of π/2 (the worst cancellation), their neighbours within a few ulps,
        // and the branch boundaries of the reduction (π/4 … 9π/4, 2^20 π/2).
        for k in -2000i64..=2000 {
            let x = k as f64 * core::f64::consts::FRAC_PI_2;
            let mut y = x;
            for _ in 0..8 {
                same(y);
                y = y.next_up();
            }
            let mut y = x;
            for _ in 0..8 {
                same(y);
                y = y.next_down();
            }
        }
        for hi in [
            0x3fe9_21fbu64,
            0x3e46_a09e,
            0x400f_6a7a,
            0x4002_d97c,
            0x401c_463b,
            0x4015_fdbc,
            0x4012_d97c,
            0x4019_21fb,
            0x3ff9_21fb,
            0x4009_21fb,
            0x413921fb,
        ] {
            for lo in [0u64, 1, 0x5444_2d18, 0x7fff_ffff, 0xffff_ffff] {
                for d in -2i64..=2 {
                    let b = ((hi << 32) | lo).wrapping_add_signed(d);
                    same(f64::from_bits(b));
                    same(-f64::from_bits(b));
                }
            }
        }
        for m in [
            1.0e3,
            1.0e5,
            1.647_098_0e6,
            1.647_099_4e6,
            1.0e6 * core::f64::consts::PI,
        ] {
            same(m);
            same(-m);
        }
    }

    #[test]
    fn within_an_ulp_of_the_platform_libm() {
        // An independent reference (the host's sin/cos, glibc on the CI machines): bit
        // equality with libm alone would not catch an error both share.
        let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
        let mut rng = Rng(0x5eed_0003);
        for i in 0..100_000 {
            let x = if i % 2 == 0 {
                (rng.unit() - 0.5) * 100.0
            } else {
                f64::from_bits(rng.next() & 0x7fff_ffff_ffff_ffff)
                    * if i % 4 == 1 { 1.0 } else { -1.0 }
            };
            if !x.is_finite() {
                continue;
            }
            let (s, c) = sincos(x);
            assert!(ulps(s, x.sin()) <= 1, "sin {x:e}: {s:e} vs {:e}", x.sin());
            assert!(ulps(c, x.cos()) <= 1, "cos {x:e}: {c:e} vs {:e}", x.cos());
            let (sn, cn) = sincos(-x);
            assert_eq!((sn.to_bits(), cn.to_bits()), ((-s).to_bits(), c.to_bits()));
        }
    }
}
