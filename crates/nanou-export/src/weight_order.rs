//! burn → TFLite weight layouts.
//!
//! burn stores conv weights `[out, in/groups, kh, kw]`. TFLite's CONV_2D wants
//! `[out, kh, kw, in]` (OHWI, per-channel axis 0) and DEPTHWISE_CONV_2D `[1, kh, kw, c]`
//! (per-channel axis 3).

/// OIHW → OHWI for CONV_2D.
pub fn oihw_to_ohwi<T: Copy>(w: &[T], [o, i, kh, kw]: [usize; 4]) -> Vec<T> {
    let mut out = Vec::with_capacity(w.len());
    for oc in 0..o {
        for y in 0..kh {
            for x in 0..kw {
                for ic in 0..i {
                    out.push(w[((oc * i + ic) * kh + y) * kw + x]);
                }
            }
        }
    }
    out
}

/// `[c, 1, kh, kw]` → `[1, kh, kw, c]` for DEPTHWISE_CONV_2D (depth multiplier 1).
pub fn depthwise_to_1hwc<T: Copy>(w: &[T], [c, _, kh, kw]: [usize; 4]) -> Vec<T> {
    let mut out = Vec::with_capacity(w.len());
    for y in 0..kh {
        for x in 0..kw {
            for ch in 0..c {
                out.push(w[(ch * kh + y) * kw + x]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ohwi_moves_input_channel_innermost() {
        // o=2, i=3, 1×2 kernel: value = 100·o + 10·i + x.
        let w: Vec<i32> = (0..2).flat_map(|o| (0..3).flat_map(move |i| (0..2).map(move |x| 100 * o + 10 * i + x))).collect();
        let t = oihw_to_ohwi(&w, [2, 3, 1, 2]);
        assert_eq!(&t[..6], &[0, 10, 20, 1, 11, 21]);
        assert_eq!(&t[6..], &[100, 110, 120, 101, 111, 121]);
    }

    #[test]
    fn depthwise_moves_channel_innermost() {
        // c=2, 2×1 kernel: value = 10·c + y.
        let t = depthwise_to_1hwc(&[0, 1, 10, 11], [2, 1, 2, 1]);
        assert_eq!(t, vec![0, 10, 1, 11]);
    }
}
