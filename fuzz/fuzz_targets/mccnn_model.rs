//! MCCNN model and checkpoint files: any bytes are loaded or refused, as
//! either.
#![no_main]

use affcore::learning::mccnn::file::{parse_checkpoint, parse_model};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = parse_model(data, "fuzz.safetensors");
    let _ = parse_checkpoint(data, "fuzz.ckpt.safetensors");
});
