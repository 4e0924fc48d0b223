//! The face front end: any bytes are decoded (PNG or JPEG, within the size
//! limits) or refused; a decoded frame becomes a face in [0, 1].
#![no_main]

use std::path::Path;

use affcore_components::media::face_image;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(frame) = affcore::io::media::decode_frame(data, Path::new("fuzz.png")) {
        let face = face_image(&frame);
        assert!(
            face.iter().all(|v| (0.0..=1.0).contains(v)),
            "a face outside [0, 1]"
        );
    }
});
