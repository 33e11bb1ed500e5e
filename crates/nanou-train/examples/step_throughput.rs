//! Images/s of one training step on the CPU (flex backend), for ARCHITECTURE.md's comparison
//! with TensorFlow: student QAD step with and without the teacher forward, teacher step, and
//! float student step.
//!
//! `cargo run --release -p nanou-train --example step_throughput -- [teacher_width] [steps]`

use std::time::Instant;

use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use burn::tensor::Distribution;
use nanou_train::run::loss::{DistillLoss, bce_with_logits};
use nanou_train::{BuNetConfig, NanoUConfig, QuantMode};

fn main() {
    let mut args = std::env::args().skip(1);
    let width: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    nanou_flex_ops::allocator::keep_freed_memory();
    let plain = Device::flex();
    let device = plain.clone().autodiff();
    device.seed(1);
    let input = |n: usize, d: &Device| Tensor::<4>::random([n, 3, 60, 80], Distribution::Uniform(-1.0, 1.0), d);
    let labels = |n: usize, d: &Device| Tensor::<4>::random([n, 1, 60, 80], Distribution::Bernoulli(0.5), d);
    let ones = |n: usize, d: &Device| Tensor::<4>::ones([n, 1, 60, 80], d);

    // Student QAD step, batch 16: with and without the teacher forward.
    let teacher = BuNetConfig::new().with_width_multiplier(width).init(&plain).expect("teacher").valid();
    let loss_fn = DistillLoss { temperature: 4.0, alpha: 0.5 };
    for with_teacher in [true, false] {
        let mut model = NanoUConfig::new().init(&device);
        let mut qs = model.new_quant_state(0.01);
        let mut optim = AdamWConfig::new().with_weight_decay(1e-4).init();
        let n = 16;
        let fixed_teacher = Tensor::<4>::random([n, 1, 60, 80], Distribution::Normal(0.0, 2.0), &device);
        let mut timed = 0.0;
        for step in 0..steps + 1 {
            let x = input(n, &device);
            let t0 = Instant::now();
            let zt = if with_teacher {
                teacher.forward(x.clone().without_autodiff()).to_device(&device)
            } else {
                fixed_teacher.clone()
            };
            qs.begin(QuantMode::Observe);
            let zs = model.forward(x, &mut qs).expect("forward");
            let loss = loss_fn.forward(zs, zt, labels(n, &device), ones(n, &device));
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(1e-3, model, grads);
            if step > 0 {
                timed += t0.elapsed().as_secs_f64(); // first step is warm-up
            }
        }
        let name = if with_teacher { "student QAD+KD step, teacher forward included" } else { "student QAD+KD step, precomputed teacher logits" };
        println!("{name} (batch 16, teacher width {width}): {:.1} images/s", (steps * n) as f64 / timed);
    }

    // Float student step (no fake quantization), batch 16.
    {
        let mut model = NanoUConfig::new().init(&device);
        let mut qs = model.new_quant_state(0.01);
        let mut optim = AdamWConfig::new().init();
        let n = 16;
        let mut timed = 0.0;
        for step in 0..steps + 1 {
            let x = input(n, &device);
            let t0 = Instant::now();
            qs.begin(QuantMode::Float);
            let zs = model.forward(x, &mut qs).expect("forward");
            let loss = bce_with_logits(zs, labels(n, &device), ones(n, &device));
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(1e-3, model, grads);
            if step > 0 {
                timed += t0.elapsed().as_secs_f64();
            }
        }
        println!("student float step (batch 16): {:.1} images/s", (steps * n) as f64 / timed);
    }

    // Teacher step, batch 8, and teacher forward.
    {
        let mut model = BuNetConfig::new().with_width_multiplier(width).init(&device).expect("teacher");
        let mut optim = AdamWConfig::new().with_weight_decay(1e-3).init();
        let n = 8;
        let mut timed = 0.0;
        for step in 0..steps.min(3) + 1 {
            let x = input(n, &device);
            let t0 = Instant::now();
            let loss = bce_with_logits(model.forward(x), labels(n, &device), ones(n, &device));
            let grads = GradientsParams::from_grads(loss.backward(), &model);
            model = optim.step(1e-3, model, grads);
            if step > 0 {
                timed += t0.elapsed().as_secs_f64();
            }
        }
        println!("teacher step (batch 8, width {width}): {:.2} images/s", (steps.min(3) * n) as f64 / timed);
        let t0 = Instant::now();
        let reps = steps.min(3);
        for _ in 0..reps {
            let _ = teacher.forward(input(n, &plain)).into_data();
        }
        println!("teacher forward (batch 8, width {width}): {:.1} images/s", (reps * n) as f64 / t0.elapsed().as_secs_f64());
    }
}
