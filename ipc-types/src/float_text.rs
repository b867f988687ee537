//! Floating-point numbers as CSV text, fast: the same text as Rust's `Display` for `f64` (the shortest
//! decimal that reads back to the same value, never in exponent form), byte for byte, and faster
//! (BENCHMARKS.md, `benches/float_text.rs`).
//!
//! The digits come from Ryū (Adams, "Ryū: fast float-to-string conversion", PLDI 2018; the `ryu` crate), which
//! gives the same shortest, closest digits as the standard library's Grisu/Dragon except where two shortest
//! decimals are equally close to the value: Ryū then takes the even last digit, the standard library the
//! one away from zero. Such a tie needs the value's exact decimal expansion to be one digit longer than the
//! shortest, i.e. at most 18 significant digits. A value m·2^e (m odd) with e < 0 has the exact expansion
//! m·5^(−e) / 10^(−e), whose digits number at least 0.699·(−e): with −e > 25 it has more than 18, so no tie;
//! the few others (short binary fractions: 0.5, 3.75 …) and integers from 2^52 up are written by `Display`
//! itself, and integers below 2^52 by integer formatting. Ryū's exponent form (`1.5e-7`) is expanded into
//! `Display`'s plain digits.

use std::fmt::Write;

/// Append `v` to `s` exactly as `write!(s, "{v}")` would (module doc).
pub fn push_f64(s: &mut String, v: f64) {
    let bits = v.to_bits();
    let negative = bits >> 63 == 1;
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    if biased == 0x7ff {
        // inf, NaN
        let _ = write!(s, "{v}");
        return;
    }
    if biased == 0 && fraction == 0 {
        s.push_str(if negative { "-0" } else { "0" });
        return;
    }
    // v = ±m·2^e with m odd
    let (m, e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    let tz = m.trailing_zeros() as i32;
    let (m, e) = (m >> tz, e + tz);
    if e >= 0 {
        if e <= 10 && m < (1u64 << 42) {
            if negative {
                s.push('-');
            }
            let _ = write!(s, "{}", m << e);
        } else {
            let _ = write!(s, "{v}");
        }
        return;
    }
    if e >= -25 {
        let _ = write!(s, "{v}");
        return;
    }
    let mut buf = ryu::Buffer::new();
    let r = buf.format_finite(v);
    // (The exponent is within its last 5 bytes: searched from the end; the mantissa is "d" or "d.ddd".)
    let Some(at) = r.bytes().rposition(|c| c == b'e') else {
        // plain form: `Display` writes integers without ".0"
        s.push_str(r.strip_suffix(".0").unwrap_or(r));
        return;
    };
    let exp: i32 = r[at + 1..].parse().unwrap_or(0);
    let mut mantissa = &r[..at];
    if let Some(rest) = mantissa.strip_prefix('-') {
        s.push('-');
        mantissa = rest;
    }
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let n = (int.len() + frac.len()) as i32;
    let point = int.len() as i32 + exp;
    if point <= 0 {
        s.push_str("0.");
        push_zeros(s, (-point) as usize);
        s.push_str(int);
        s.push_str(frac);
    } else if point >= n {
        s.push_str(int);
        s.push_str(frac);
        push_zeros(s, (point - n) as usize);
    } else {
        // 0 < point < n: the point falls within the digits int ++ frac.
        let p = point as usize;
        if p <= int.len() {
            s.push_str(&int[..p]);
            s.push('.');
            s.push_str(&int[p..]);
            s.push_str(frac);
        } else {
            let q = p - int.len();
            s.push_str(int);
            s.push_str(&frac[..q]);
            s.push('.');
            s.push_str(&frac[q..]);
        }
    }
}

/// Append `n` zeros.
fn push_zeros(s: &mut String, mut n: usize) {
    const ZEROS: &str = "0000000000000000000000000000000000000000000000000000000000000000";
    while n > 0 {
        let k = n.min(ZEROS.len());
        s.push_str(&ZEROS[..k]);
        n -= k;
    }
}

#[cfg(test)]
mod tests {
    use super::push_f64;
    use std::fmt::Write;

    fn same(v: f64) -> bool {
        let (mut a, mut b) = (String::new(), String::new());
        push_f64(&mut a, v);
        let _ = write!(b, "{v}");
        assert_eq!(a, b, "{v:e} (bits {:#x})", v.to_bits());
        a == b
    }

    #[test]
    fn writes_what_display_writes() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -3.0,
            0.1,
            0.5,
            3.75,
            1e-5,
            1e-6,
            1e-7,
            1e15,
            1e16,
            1e21,
            1e300,
            5e-324,
            1e-320,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            4503599627370496.0,
            9007199254740993.0,
            1178.0972450961724,
            // ties of two shortest decimals (Ryū alone writes …494.2, 92603164.00195312 → …0195311)
            2129393562938494.0 + 0.25,
            92603164.0 + 1.0 / 512.0,
            1.0000076293945312,
        ] {
            same(v);
        }
        // random bit patterns, decimal-scaled values, short binary fractions and times k·dt
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for i in 0..100_000u64 {
            let r = next();
            same(f64::from_bits(r));
            let scaled = (r >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi((r % 61) as i32 - 30);
            same(if r & 1 == 0 { scaled } else { -scaled });
            let k = (r % 53) as u32 + 1;
            let dyadic =
                ((r >> 8) & ((1u64 << k) - 1)) as f64 * 2f64.powi(((r >> 3) % 140) as i32 - 80);
            same(dyadic);
            same(i as f64 * 1e-4);
        }
    }
}
