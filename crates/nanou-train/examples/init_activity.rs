//! How much of a fresh Nano-U student is alive: for each of its 28 ReLU layers, the share of
//! activations that are zero and the share of pixels where every channel is zero, in training
//! mode (batch statistics) on real frames, for several seeds and initial BN shifts β.
//!
//! `cargo run --release -p nanou-train --example init_activity -- DATA_ROOT [seeds] [betas]`
//! e.g. `… -- runs/quality/data 1,2,3,4 0,0.5,1`

use std::path::Path;

use burn::prelude::*;
use nanou_data::{Dataset, LoadOptions, Split};
use nanou_train::NanoUConfig;
use nanou_train::quant::qconv_bn::BnConfig;
use nanou_train::QuantMode;
use nanou_train::run::batch::make_batch;

fn list<T: std::str::FromStr>(arg: Option<String>, default: &str) -> Vec<T> {
    arg.unwrap_or_else(|| default.into()).split(',').filter_map(|s| s.parse().ok()).collect()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let root = args.next().expect("usage: init_activity DATA_ROOT [seeds] [betas]");
    let seeds: Vec<u64> = list(args.next(), "1,2,3,4");
    let betas: Vec<f64> = list(args.next(), "0,0.5,1");
    let data = Dataset::open(Path::new(&root), Split::Train, &LoadOptions::default()).expect("dataset");
    let picked: Vec<_> = data.samples().iter().step_by(data.len().div_ceil(8).max(1)).collect();
    let device = Device::flex().autodiff();
    let batch = make_batch(&picked, None, &device).expect("batch");
    println!("beta seed | zero share per ReLU layer (enc1 … dec3) | mean | dead-pixel share: max layer, dec3 out");
    for &beta in &betas {
        for &seed in &seeds {
            device.seed(seed);
            let model = NanoUConfig::new().with_bn(BnConfig::new().with_momentum(0.1).with_beta_init(beta)).init(&device);
            let mut qs = model.new_quant_state(0.05);
            qs.begin(QuantMode::Float);
            let (mut zero, mut dead) = (Vec::new(), Vec::new());
            let mut x = batch.images.clone();
            for stage in &model.stages {
                if stage.upsample != [1, 1] {
                    let [_, _, h, w] = x.dims();
                    let size = [h * stage.upsample[0], w * stage.upsample[1]];
                    let opts = burn::tensor::ops::InterpolateOptions::new(burn::tensor::ops::InterpolateMode::Nearest).with_output_size(size);
                    x = burn::tensor::module::interpolate(x, opts);
                }
                for block in &stage.blocks {
                    for layer in [&block.depthwise, &block.pointwise] {
                        x = layer.forward(x, None, &mut qs).expect("forward").0;
                        let off = x.clone().equal_elem(0.0).float();
                        zero.push(off.clone().mean().into_scalar::<f32>());
                        // A pixel is dead when all its channels are off: the min over channels is 1.
                        dead.push(off.min_dim(1).mean().into_scalar::<f32>());
                    }
                }
                if stage.pool != [1, 1] {
                    x = burn::tensor::module::max_pool2d(x, burn::tensor::ops::MaxPoolOptions::new(stage.pool).with_stride(stage.pool));
                }
            }
            let mean = zero.iter().sum::<f32>() / zero.len() as f32;
            let shares: Vec<String> = zero.iter().map(|z| format!("{:.2}", z)).collect();
            let max_dead = dead.iter().cloned().fold(0.0f32, f32::max);
            println!("{beta:.1} {seed:>4} | {} | {mean:.3} | {max_dead:.3}, {:.3}", shares.join(" "), dead.last().unwrap());
        }
    }
}
