//! MCCNN model files: any bytes are loaded or refused.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = affcore::learning::mccnn::file::parse_model(data, "fuzz.safetensors");
});
