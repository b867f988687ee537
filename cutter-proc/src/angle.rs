//! Angles reduced to one turn, fast and exactly as `f64::rem_euclid(TAU)` reduces them.
//!
//! The spindle angle Ω·t is not wrapped (10⁵–10⁶ rad over a program), and the dexel engine reduces angle
//! differences to [0, 2π) several times per ray and per edge element. `rem_euclid` goes through `fmod`, whose
//! software division costs about one loop per bit of the quotient; here the quotient comes from one division
//! and the remainder from one fused multiply-add, bit for bit the same result:
//! - `fmod`'s remainder r = x − q·2π (q = trunc(x / 2π), 2π the f64 constant) is exactly representable, so
//!   `q.mul_add(−2π, x)`, rounded once, is exact when q is right;
//! - the rounded division gives q or its neighbour; a remainder out of [0, 2π) (or (−2π, 0] for x < 0)
//!   shows the neighbour, and the remainder is recomputed with q corrected;
//! - a zero remainder takes the sign of x, as `fmod`'s does; then `rem_euclid`'s own step (adding 2π to a
//!   negative remainder) is done as it does it.
//!
//! `tests` compares the bits with `rem_euclid` over large, small, negative values and values next to multiples
//! of 2π.

use std::f64::consts::TAU;

/// `x.rem_euclid(TAU)`, bit for bit (module doc).
#[inline]
pub fn rem_euclid_tau(x: f64) -> f64 {
    // (Beyond 2^52 the quotient's integer is not exact in f64; NaN and ±∞ as rem_euclid gives them.)
    if x.is_nan() || x.abs() >= 4.5e15 {
        return x.rem_euclid(TAU);
    }
    let mut q = (x / TAU).trunc();
    let mut r = q.mul_add(-TAU, x);
    if x >= 0.0 {
        if r < 0.0 {
            q -= 1.0;
            r = q.mul_add(-TAU, x);
        } else if r >= TAU {
            q += 1.0;
            r = q.mul_add(-TAU, x);
        }
    } else if r > 0.0 {
        q += 1.0;
        r = q.mul_add(-TAU, x);
    } else if r <= -TAU {
        q -= 1.0;
        r = q.mul_add(-TAU, x);
    }
    if r == 0.0 {
        return 0.0f64.copysign(x);
    }
    if r < 0.0 {
        r + TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::rem_euclid_tau;
    use std::f64::consts::TAU;

    fn same(x: f64) {
        let (a, b) = (rem_euclid_tau(x), x.rem_euclid(TAU));
        assert!(
            a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
            "x = {x:e} ({:#x}): {a:e} vs rem_euclid {b:e}",
            x.to_bits()
        );
    }

    #[test]
    fn reduces_as_rem_euclid_does() {
        for x in [
            0.0,
            -0.0,
            TAU,
            -TAU,
            2.0 * TAU,
            -3.0 * TAU,
            1e-300,
            -1e-300,
            5e-324,
            -5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            4.4e15,
            -4.4e15,
            4.6e15,
            1e300,
            std::f64::consts::PI,
            -std::f64::consts::PI,
        ] {
            same(x);
        }
        let mut s: u64 = 0x2545_F491_4F6C_DD1D;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for _ in 0..200_000 {
            let r = next();
            let unit = (r >> 11) as f64 / (1u64 << 53) as f64;
            let sign = if r & 1 == 0 { 1.0 } else { -1.0 };
            // spindle-like angles up to 10⁷ rad, small angles, any magnitude
            same(sign * unit * 1e7);
            same(sign * unit * 10.0);
            same(sign * unit * 10f64.powi((r % 40) as i32 - 20));
            // next to a multiple of 2π: a few ulps either side of k·TAU (rounded)
            let k = (r >> 40) as f64;
            let m = k * TAU;
            let mut y = m;
            for _ in 0..3 {
                y = f64::from_bits(y.to_bits() + 1);
                same(y);
                same(-y);
            }
            let mut y = m;
            for _ in 0..3 {
                y = f64::from_bits(y.to_bits().saturating_sub(1));
                same(y);
                same(-y);
            }
        }
    }
}
