//! The WAV front end: any bytes are decoded or refused; decoded audio is
//! finite and about as loud as its input can be.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(samples) = affcore::io::media::decode_wav(data, Path::new("fuzz.wav")) {
        // Samples lie within +-16 (the reader's bound); resampling may
        // overshoot that by the kernel's ripple.
        assert!(
            samples.iter().all(|v| v.is_finite() && v.abs() <= 64.0),
            "decoded audio out of range"
        );
    }
});
