//! `seeded_init` draws a whole model while it holds the generator, and loading a checkpoint
//! into a fresh model draws nothing, so neither can steal numbers from a concurrent seeded run.
//! Its own binary: nothing else in this process draws from burn's shared generator, and
//! [`SERIAL`] keeps the two tests apart.

use std::sync::Mutex;

use burn::prelude::*;
use burn::store::ModuleRecord;
use burn::tensor::{Bytes, Distribution};
use nanou_train::{NanoU, NanoUConfig, seeded_init};

static SERIAL: Mutex<()> = Mutex::new(());

fn draw(device: &Device) -> Vec<f32> {
    Tensor::<1>::random([8], Distribution::Uniform(0.0, 1.0), device).into_data().try_to_vec().unwrap()
}

fn seeded_student(device: &Device) -> NanoU {
    seeded_init(device, 3, || Ok::<_, ()>(NanoUConfig::new().init(device))).unwrap()
}

#[test]
fn seeded_init_draws_everything_before_it_returns() {
    let _serial = SERIAL.lock().unwrap();
    let device = Device::flex();
    let a = seeded_student(&device);
    let after_init = draw(&device);
    device.seed(3);
    assert_ne!(after_init, draw(&device), "the initialisation consumed the stream before returning");
    // A draw between building and first reading the model must not change its weights.
    let b = seeded_student(&device);
    let _ = draw(&device);
    for (wa, wb) in [(a.head.weight.val(), b.head.weight.val()), (a.stages[0].blocks[0].depthwise.weight.val(), b.stages[0].blocks[0].depthwise.weight.val())] {
        assert_eq!(wa.into_data(), wb.into_data());
    }
}

#[test]
fn loading_a_record_into_a_fresh_model_draws_nothing() {
    let _serial = SERIAL.lock().unwrap();
    let device = Device::flex();
    let bytes = seeded_student(&device).into_record().into_bytes().unwrap().to_vec();
    device.seed(9);
    let untouched = draw(&device);
    device.seed(9);
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes)).unwrap();
    let loaded = NanoUConfig::new().init(&device).try_load_record(record).unwrap();
    let _ = loaded.head.weight.val();
    assert_eq!(draw(&device), untouched);
}
