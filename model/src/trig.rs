//! `sin_cos` without a libm call, for the algorithms that are allowed to differ from the
//! recorder's in the last bit ([`crate::panda::aba`], [`crate::panda::crba_fast`],
//! [`crate::panda::fk_fast`]).
//!
//! Seven libm `sin_cos` calls are most of a forward-kinematics pass (`baseline/sin_cos_7` in
//! `model/benches/panda.rs`). [`sin_cos`] reduces the argument by `π/2` (Cody–Waite, fdlibm's
//! two-part constant with its tail carried along) and evaluates fdlibm's `__kernel_sin` and
//! `__kernel_cos` polynomials on `[-π/4, π/4]`, branch-free but for the quadrant's swap: the
//! results are within one unit of 2⁻⁵³ (absolute) of libm's for `|x| ≤ 1e4` (tested), and are
//! libm's own beyond that and for non-finite `x`.

const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
/// The first 33 bits of π/2, and π/2 minus them (fdlibm's `pio2_1`, `pio2_1t`).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
/// 1.5 · 2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUND: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`; see the module documentation for the accuracy.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() <= 1e4) {
        return x.sin_cos();
    }
    let fnq = (x * FRAC_2_PI + ROUND) - ROUND;
    let n = fnq as i64;
    // x - n π/2 as y0 + y1.
    let r = x - fnq * PIO2_1;
    let w = fnq * PIO2_1T;
    let y0 = r - w;
    let y1 = (r - y0) - w;
    let z = y0 * y0;
    // __kernel_sin(y0, y1, 1).
    let v = z * y0;
    let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let sin = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * S1);
    // __kernel_cos(y0, y1).
    let rc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cos = one_minus + (((1.0 - one_minus) - hz) + (z * rc - y0 * y1));
    match n & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Within 2⁻⁵³ of libm's, absolutely, on the joint range and far beyond; exactly libm's
    /// outside `|x| ≤ 1e4`.
    #[test]
    fn within_one_unit_of_libm() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let tol = f64::EPSILON / 2.0;
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            let err = (s - ls).abs().max((c - lc).abs());
            worst = worst.max(err);
            assert!(
                err <= tol,
                "x = {x:e}: ({s:e}, {c:e}) vs libm ({ls:e}, {lc:e})"
            );
        };
        for _ in 0..1_000_000 {
            check(rng.random_range(-4.0..4.0));
        }
        for _ in 0..100_000 {
            check(rng.random_range(-1e4..1e4));
        }
        for k in -8..=8 {
            // Next to the multiples of π/2, where the reduction cancels.
            let x = k as f64 * std::f64::consts::FRAC_PI_2;
            for d in [0.0, 1e-12, -1e-12, 1e-7, -1e-7] {
                check(x + d);
            }
        }
        for x in [0.0, -0.0, 1e-300, -1e-300, 1e4, -1e4, f64::MIN_POSITIVE] {
            check(x);
        }
        eprintln!("trig::sin_cos vs libm: largest difference {worst:e}");
        for x in [1e4 + 1.0, -3e7, 1e300, f64::INFINITY, f64::NAN] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(
                s.to_bits() == ls.to_bits() && c.to_bits() == lc.to_bits(),
                "{x}"
            );
        }
    }
}
