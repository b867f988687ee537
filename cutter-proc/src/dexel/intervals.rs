//! Material intervals along one dexel ray: a sorted list of disjoint [start, end] segments (ray coordinates,
//! m, relative to the stock's lower face on that axis, stored as f32: 7 nm resolution over 0.1 m).
//!
//! Up to three intervals are stored inline (no heap); a ray cut into more pieces spills to a `Vec` (rare: a
//! ray crossed by several separate tool passes).

const INLINE: usize = 3;

/// Sorted, disjoint material intervals of one ray.
#[derive(Debug, Clone, PartialEq)]
pub enum IntervalList {
    /// At most three intervals, the first `len` of `iv` are valid.
    Inline { len: u8, iv: [[f32; 2]; INLINE] },
    /// More intervals.
    Heap(Vec<[f32; 2]>),
}

impl IntervalList {
    /// One interval [a, b] (or none when b ≤ a).
    pub fn single(a: f32, b: f32) -> Self {
        let mut iv = [[0.0; 2]; INLINE];
        iv[0] = [a, b];
        Self::Inline {
            len: u8::from(b > a),
            iv,
        }
    }

    /// The intervals.
    #[inline]
    pub fn as_slice(&self) -> &[[f32; 2]] {
        match self {
            Self::Inline { len, iv } => &iv[..*len as usize],
            Self::Heap(v) => v,
        }
    }

    /// Total material length.
    pub fn length(&self) -> f64 {
        self.as_slice().iter().map(|[a, b]| f64::from(b - a)).sum()
    }

    /// Remove [lo, hi]; returns the length removed.
    pub fn subtract(&mut self, lo: f32, hi: f32) -> f64 {
        if hi <= lo {
            return 0.0;
        }
        let cur = self.as_slice();
        // quick reject: no overlap
        if cur.iter().all(|&[a, b]| b <= lo || a >= hi) {
            return 0.0;
        }
        let mut removed = 0.0f64;
        let mut out = [[0.0f32; 2]; INLINE + 1];
        let mut n = 0usize;
        let mut spill: Option<Vec<[f32; 2]>> = None;
        {
            let mut push = |x: [f32; 2]| {
                if let Some(v) = spill.as_mut() {
                    v.push(x);
                } else if n < out.len() {
                    out[n] = x;
                    n += 1;
                } else {
                    let mut v = out.to_vec();
                    v.push(x);
                    spill = Some(v);
                }
            };
            for &[a, b] in cur {
                if b <= lo || a >= hi {
                    push([a, b]);
                    continue;
                }
                removed += f64::from(b.min(hi) - a.max(lo));
                if a < lo {
                    push([a, lo]);
                }
                if b > hi {
                    push([hi, b]);
                }
            }
        }
        *self = match spill {
            Some(v) => Self::Heap(v),
            None if n <= INLINE => {
                let mut iv = [[0.0; 2]; INLINE];
                iv[..n].copy_from_slice(&out[..n]);
                Self::Inline { len: n as u8, iv }
            }
            None => Self::Heap(out[..n].to_vec()),
        };
        removed
    }

    /// The interval containing `s` (closed), if any.
    #[inline]
    pub fn containing(&self, s: f32) -> Option<[f32; 2]> {
        self.as_slice()
            .iter()
            .copied()
            .find(|&[a, b]| a <= s && s <= b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtract_splits_trims_and_spills() {
        let mut l = IntervalList::single(0.0, 10.0);
        assert_eq!(l.subtract(2.0, 3.0), 1.0);
        assert_eq!(l.as_slice(), &[[0.0, 2.0], [3.0, 10.0]]);
        assert_eq!(l.subtract(-1.0, 0.5), 0.5);
        assert_eq!(l.subtract(4.0, 5.0), 1.0);
        assert_eq!(l.subtract(6.0, 7.0), 1.0);
        assert!(matches!(l, IntervalList::Heap(_)));
        assert_eq!(
            l.as_slice(),
            &[[0.5, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 10.0]]
        );
        assert_eq!(l.subtract(1.0, 8.0), 1.0 + 1.0 + 1.0 + 1.0);
        assert_eq!(l.as_slice(), &[[0.5, 1.0], [8.0, 10.0]]);
        assert_eq!(l.subtract(20.0, 30.0), 0.0);
        assert!((l.length() - 2.5).abs() < 1e-12);
        assert_eq!(l.containing(9.0), Some([8.0, 10.0]));
        assert_eq!(l.containing(5.0), None);
        assert_eq!(l.subtract(0.0, 10.0), 2.5);
        assert!(l.as_slice().is_empty());
    }
}
