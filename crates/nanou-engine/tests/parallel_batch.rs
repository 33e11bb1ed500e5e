//! `Model::run_batch_parallel` gives the bytes of running the samples one by one, whatever
//! the pool size and however the samples divide among the threads.

use nanou_engine::Model;

fn xorshift_bytes(n: usize, mut state: u32) -> Vec<i8> {
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as i8
        })
        .collect()
}

#[test]
fn any_pool_size_gives_the_one_by_one_bytes() {
    let model = Model::load(nanou_testkit::model_path("TinyAgri")).unwrap();
    let (isz, osz) = (model.input().byte_len(), model.output().byte_len());
    let n = 7; // not a multiple of 2, 3 or 4: the last worker gets a short run
    let input = xorshift_bytes(n * isz, 0x9e37_79b9);
    let mut one_by_one = vec![0i8; n * osz];
    let mut serial = model.clone();
    for (x, y) in input.chunks(isz).zip(one_by_one.chunks_mut(osz)) {
        serial.run(x, y).unwrap();
    }
    for threads in [1, 2, 3, 4, 8] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut out = vec![0i8; n * osz];
        let done = pool.install(|| model.run_batch_parallel(&input, &mut out)).unwrap();
        assert_eq!(done, n);
        assert!(out == one_by_one, "{threads} threads: outputs differ from one-by-one runs");
    }
}

#[test]
fn a_mismatched_output_is_an_error_not_a_panic() {
    let model = Model::load(nanou_testkit::model_path("TinyAgri")).unwrap();
    let (isz, osz) = (model.input().byte_len(), model.output().byte_len());
    let input = vec![0i8; 3 * isz];
    let mut short = vec![0i8; 2 * osz];
    assert!(model.run_batch_parallel(&input, &mut short).is_err());
    assert!(model.run_batch_parallel(&input[1..], &mut short).is_err());
}
