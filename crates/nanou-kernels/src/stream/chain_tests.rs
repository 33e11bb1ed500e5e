//! A streamed RESIZE ×2 → DW 3×3 → PW → DW 3×3 → PW chain against the whole-tensor kernels.

extern crate std;
use std::vec;
use std::vec::Vec;

use super::*;
use crate::conv::{ConvParams, conv_2d};
use crate::depthwise_conv::{DepthwiseParams, depthwise_conv_2d};
use crate::quant::{FixedMultiplier, FusedActivation, QuantParams};
use crate::resize_nearest::{ResizeNearestParams, resize_nearest};
use crate::shape::{Padding, Shape4, WindowSpec};

struct Rng(u32);
impl Rng {
    fn next(&mut self) -> u32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        self.0
    }
    fn bytes(&mut self, n: usize) -> Vec<i8> {
        (0..n).map(|_| self.next() as i8).collect()
    }
    fn biases(&mut self, n: usize) -> Vec<i32> {
        (0..n).map(|_| (self.next() % 4001) as i32 - 2000).collect()
    }
    fn scales(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| 0.002 + (self.next() % 1000) as f32 * 1e-5).collect()
    }
}

const Q_IN: QuantParams = QuantParams { scale: 0.05, zero_point: -3 };
const Q_MID: QuantParams = QuantParams { scale: 0.04, zero_point: -128 };
const Q_OUT: QuantParams = QuantParams { scale: 0.06, zero_point: 5 };

struct Layer {
    filter: Vec<i8>,
    bias: Vec<i32>,
    scales: Vec<f32>,
}

fn layer(rng: &mut Rng, weights: usize, channels: usize) -> Layer {
    Layer { filter: rng.bytes(weights), bias: rng.biases(channels), scales: rng.scales(channels) }
}

/// Runs the chain both ways on a `h × w × c` source upsampled by `fy × fx` and compares.
#[allow(clippy::too_many_arguments)]
fn check_chain(h: usize, w: usize, c: usize, mid: usize, fy: usize, fx: usize, resize: ResizeNearestParams, seed: u32) {
    let mut rng = Rng(seed);
    let src_shape = Shape4::new(1, h, w, c);
    let src = rng.bytes(src_shape.len());
    let up = Shape4::new(1, h * fy, w * fx, c);
    let (dw1, pw1, dw2, pw2) = (layer(&mut rng, 9 * c, c), layer(&mut rng, mid * c, mid), layer(&mut rng, 9 * mid, mid), layer(&mut rng, c * mid, c));
    let dw_spec = WindowSpec::new(Padding::Same, 3, 3, 1, 1);
    let pw_spec = WindowSpec::new(Padding::Valid, 1, 1, 1, 1);
    let (mut m1, mut m2, mut m3, mut m4) = (vec![FixedMultiplier::default(); c], vec![FixedMultiplier::default(); mid], vec![FixedMultiplier::default(); mid], vec![FixedMultiplier::default(); c]);
    let pd1 = DepthwiseParams::new(dw_spec, 1, up, Q_IN, &dw1.scales, Q_MID, FusedActivation::Relu, &mut m1).unwrap();
    let pp1 = ConvParams::new(pw_spec, Shape4::new(1, up.h, up.w, c), Q_MID, &pw1.scales, Q_OUT, FusedActivation::None, &mut m2).unwrap();
    let s_mid = Shape4::new(1, up.h, up.w, mid);
    let pd2 = DepthwiseParams::new(dw_spec, 1, s_mid, Q_OUT, &dw2.scales, Q_MID, FusedActivation::Relu6, &mut m3).unwrap();
    let pp2 = ConvParams::new(pw_spec, s_mid, Q_MID, &pw2.scales, Q_IN, FusedActivation::Relu, &mut m4).unwrap();

    // Whole tensors, op by op.
    let mut t_up = vec![0_i8; up.len()];
    resize_nearest(resize, src_shape, &src, up, &mut t_up).unwrap();
    let mut t1 = vec![0_i8; up.len()];
    depthwise_conv_2d(&pd1, up, &t_up, Shape4::new(1, 3, 3, c), &dw1.filter, Some(&dw1.bias), up, &mut t1).unwrap();
    let mut t2 = vec![0_i8; s_mid.len()];
    conv_2d(&pp1, up, &t1, Shape4::new(mid, 1, 1, c), &pw1.filter, Some(&pw1.bias), s_mid, &mut t2).unwrap();
    let mut t3 = vec![0_i8; s_mid.len()];
    depthwise_conv_2d(&pd2, s_mid, &t2, Shape4::new(1, 3, 3, mid), &dw2.filter, Some(&dw2.bias), s_mid, &mut t3).unwrap();
    let mut want = vec![0_i8; up.len()];
    conv_2d(&pp2, s_mid, &t3, Shape4::new(c, 1, 1, mid), &pw2.filter, Some(&pw2.bias), up, &mut want).unwrap();

    // Streamed: two 3-row line buffers (upsampled input, first PW output) and two row scratches.
    let (mut st_a, mut st_b) = (vec![0_i8; 3 * up.w * c], vec![0_i8; 3 * up.w * mid]);
    let mut lines_a = LineBuffer::new(&mut st_a, up.w * c, 3).unwrap();
    let mut lines_b = LineBuffer::new(&mut st_b, up.w * mid, 3).unwrap();
    let (mut row_c, mut row_m) = (vec![0_i8; up.w * c], vec![0_i8; up.w * mid]);
    let mut got = vec![0_i8; up.len()];
    for (r, out) in got.chunks_exact_mut(up.w * c).enumerate() {
        // Pull PW1 rows into lines_b until DW2's row r has its inputs.
        let need_b = depthwise_input_rows(&pd2, r, s_mid.h);
        while lines_b.end() < need_b.end {
            let rb = lines_b.end();
            let need_a = depthwise_input_rows(&pd1, rb, up.h);
            while lines_a.end() < need_a.end {
                let sr = upsampled_source_row(resize, lines_a.end(), h, up.h);
                let src_row = &src[sr * w * c..][..w * c];
                lines_a.push_with(|slot| upsample_row(resize, c, w, src_row, up.w, slot).unwrap());
            }
            depthwise_row(&pd1, up, &lines_a, &dw1.filter, Some(&dw1.bias), rb, &mut row_c).unwrap();
            lines_b.push_with(|slot| pointwise_row(&pp1, c, mid, &row_c, &pw1.filter, Some(&pw1.bias), slot).unwrap());
        }
        depthwise_row(&pd2, s_mid, &lines_b, &dw2.filter, Some(&dw2.bias), r, &mut row_m).unwrap();
        pointwise_row(&pp2, mid, c, &row_m, &pw2.filter, Some(&pw2.bias), out).unwrap();
    }
    assert_eq!(got, want, "h={h} w={w} c={c} mid={mid} ×{fy}×{fx} {resize:?}");
}

const HALF: ResizeNearestParams = ResizeNearestParams { align_corners: false, half_pixel_centers: true };
const PLAIN: ResizeNearestParams = ResizeNearestParams { align_corners: false, half_pixel_centers: false };

#[test]
fn streamed_chain_matches_whole_tensor_kernels_fast_path_channels() {
    // 8 and 16 channels take the const-generic fast paths (with the feature on).
    check_chain(5, 7, 8, 16, 2, 2, HALF, 0x1234_5678);
    check_chain(4, 6, 8, 8, 3, 3, PLAIN, 0x0bad_cafe);
}

#[test]
fn streamed_chain_matches_whole_tensor_kernels_general_channels() {
    // 5 and 7 channels have no specialisation: the general kernels run.
    check_chain(3, 9, 5, 7, 2, 2, HALF, 0xdead_beef);
    check_chain(1, 1, 5, 7, 2, 1, PLAIN, 0x5eed_0001);
}

#[test]
fn missing_rows_are_an_error_not_a_panic() {
    let mut m = [FixedMultiplier::default(); 2];
    let s = Shape4::new(1, 4, 4, 2);
    let p = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, Q_IN, &[0.01, 0.01], Q_OUT, FusedActivation::None, &mut m).unwrap();
    let mut st = [0_i8; 24];
    let mut lines = LineBuffer::new(&mut st, 8, 3).unwrap();
    lines.push_with(|r| r.fill(1));
    let mut out = [0_i8; 8];
    // Row 0 reads input rows 0..2; only row 0 is held.
    assert!(depthwise_row(&p, s, &lines, &[1; 18], None, 0, &mut out).is_err());
    assert_eq!(depthwise_input_rows(&p, 0, 4), 0..2);
    assert_eq!(depthwise_input_rows(&p, 3, 4), 2..4);
    assert!(depthwise_row(&p, s, &lines, &[1; 18], None, 9, &mut out).is_err());
}

/// DW 3×3 SAME → MAX_POOL 2×2 (stride 2, SAME and VALID), streamed vs whole tensors.
fn check_dw_pool(h: usize, w: usize, c: usize, padding: Padding, seed: u32) {
    use crate::pool::{PoolParams, max_pool_2d};
    let mut rng = Rng(seed);
    let s = Shape4::new(1, h, w, c);
    let x = rng.bytes(s.len());
    let dw = layer(&mut rng, 9 * c, c);
    let mut m = vec![FixedMultiplier::default(); c];
    let pd = DepthwiseParams::new(WindowSpec::new(Padding::Same, 3, 3, 1, 1), 1, s, Q_IN, &dw.scales, Q_MID, FusedActivation::Relu, &mut m).unwrap();
    let pp = PoolParams::new("MAX_POOL_2D", WindowSpec::new(padding, 2, 2, 2, 2), s, Q_MID, FusedActivation::None).unwrap();
    let o = Shape4::new(1, pp.window.out_h, pp.window.out_w, c);
    let mut t = vec![0_i8; s.len()];
    depthwise_conv_2d(&pd, s, &x, Shape4::new(1, 3, 3, c), &dw.filter, Some(&dw.bias), s, &mut t).unwrap();
    let mut want = vec![0_i8; o.len()];
    max_pool_2d(&pp, s, &t, o, &mut want).unwrap();

    let mut st = vec![0_i8; 2 * w * c];
    let mut lines = LineBuffer::new(&mut st, w * c, 2).unwrap();
    let mut got = vec![0_i8; o.len()];
    for (r, out) in got.chunks_exact_mut(o.w * c).enumerate() {
        while lines.end() < pool_input_rows(&pp, r, h).end {
            let rr = lines.end();
            // The image rows are in `x` whole here; DW rows come from a 3-row window over it.
            let mut st_in = vec![0_i8; 3 * w * c];
            let mut lin = LineBuffer::new(&mut st_in, w * c, 3).unwrap();
            for k in 0..depthwise_input_rows(&pd, rr, h).end {
                lin.push_with(|slot| slot.copy_from_slice(&x[k * w * c..][..w * c]));
            }
            lines.push_with(|slot| depthwise_row(&pd, s, &lin, &dw.filter, Some(&dw.bias), rr, slot).unwrap());
        }
        max_pool_row(&pp, s, &lines, r, out).unwrap();
    }
    assert_eq!(got, want, "h={h} w={w} c={c} {padding:?}");
}

#[test]
fn streamed_max_pool_matches_whole_tensor_kernels() {
    check_dw_pool(6, 8, 8, Padding::Valid, 0x0000_beef);
    check_dw_pool(7, 5, 3, Padding::Same, 0x00c0_ffee);
    check_dw_pool(5, 9, 5, Padding::Valid, 0x0f00_0001);
}

/// A k×k CONV_2D (strided, dilated, SAME or VALID), streamed row by row, vs the whole tensor.
fn check_conv_rows(h: usize, w: usize, ci: usize, co: usize, spec: WindowSpec, seed: u32) {
    let mut rng = Rng(seed);
    let s = Shape4::new(1, h, w, ci);
    let x = rng.bytes(s.len());
    let fs = Shape4::new(co, spec.kernel_h, spec.kernel_w, ci);
    let l = layer(&mut rng, fs.len(), co);
    let mut m = vec![FixedMultiplier::default(); co];
    let p = ConvParams::new(spec, s, Q_IN, &l.scales, Q_OUT, FusedActivation::Relu, &mut m).unwrap();
    let o = Shape4::new(1, p.window.out_h, p.window.out_w, co);
    let mut want = vec![0_i8; o.len()];
    conv_2d(&p, s, &x, fs, &l.filter, Some(&l.bias), o, &mut want).unwrap();

    let k = (spec.kernel_h - 1) * spec.dilation_h + 1;
    let mut st = vec![0_i8; k * w * ci];
    let mut lines = LineBuffer::new(&mut st, w * ci, k).unwrap();
    let mut got = vec![0_i8; o.len()];
    for (r, out) in got.chunks_exact_mut(o.w * co).enumerate() {
        while lines.end() < conv_input_rows(&p, r, h).end {
            let rr = lines.end();
            lines.push_with(|slot| slot.copy_from_slice(&x[rr * w * ci..][..w * ci]));
        }
        conv_row(&p, s, &lines, fs, &l.filter, Some(&l.bias), r, out).unwrap();
    }
    assert_eq!(got, want, "h={h} w={w} {ci}→{co} {spec:?}");
}

#[test]
fn streamed_conv_rows_match_whole_tensor_conv() {
    check_conv_rows(7, 6, 3, 4, WindowSpec::new(Padding::Same, 3, 3, 2, 2), 0x0123_4567);
    check_conv_rows(6, 5, 2, 3, WindowSpec::new(Padding::Valid, 3, 2, 1, 1).with_dilation(2, 1), 0x0765_4321);
    check_conv_rows(5, 4, 8, 8, WindowSpec::new(Padding::Same, 1, 1, 1, 1), 0x0abc_def0);
}
