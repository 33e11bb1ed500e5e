//! Any byte string given to the `.npy` reader yields `Ok` or `Err`, never a panic; an accepted
//! array has exactly the data its shape needs, and writing it reads back equal.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nanou_engine::npy::NpyArray;

fuzz_target!(|data: &[u8]| {
    if let Ok(a) = NpyArray::from_bytes(data, "fuzz.npy") {
        assert_eq!(a.data.len(), a.len() * a.dtype.size(), "data size disagrees with the shape");
        let again = NpyArray::from_bytes(&a.to_bytes(), "again.npy").expect("a written array reads back");
        assert_eq!(again, a, "round trip changed the array");
    }
});
