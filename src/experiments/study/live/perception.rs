//! What a live participant's camera and microphone give the robot, one
//! 500 ms chunk at a time.
//!
//! The participant's page runs face detection and a facial-expression
//! model in the browser (`@vladmandic/face-api`, its tiny face detector and
//! its expression net, served by the engine) on the camera's frame at the
//! end of each chunk, and reads the microphone's last 500 ms. It sends the
//! engine the face's detection score and box, the seven expression
//! probabilities, the face cropped to the MCCNN's 64 x 64 grey input (a
//! PNG), and the chunk's audio (16-bit samples at the device's rate).
//! [`check`] refuses what is malformed, naming the field and the value.
//!
//! The default MCCNN is trained on generated clips and says nothing about a
//! real face, so a real face's arousal-valence comes from the expression
//! model: the expected position of its seven categories on the circumplex
//! ([`CIRCUMPLEX`]). The robot perceives it through its own Perception-GWR:
//! the chunk's feature is the prototype whose label is nearest that
//! arousal-valence ([`feature_for`]), so the two winners, the affective
//! memory, the cores and the mood run on the robot's own prototypes as in
//! a simulated session. A chunk without a face is a missing chunk (the
//! voice alone gives no arousal-valence here); the audio and the face crop
//! are kept in the participant's recording for training an MCCNN on them.

use std::collections::BTreeMap;

use affcore_components::media::FACE_SIDE;
use affcore_components::perception::{FEATURE_DIM, PerceptionModel};
use base64::Engine as _;
use serde::Deserialize;

/// The expression model's categories, in the order the page sends them
/// and the recording keeps them.
pub const CATEGORIES: [&str; 7] = [
    "neutral",
    "happy",
    "sad",
    "angry",
    "fearful",
    "disgusted",
    "surprised",
];

/// Each category's (arousal, valence): the arousal and pleasure that
/// Russell & Mehrabian (1977, "Evidence for a three-factor theory of
/// emotions", Journal of Research in Personality 11(3), 273-294) measured
/// for the emotion terms of the six basic expressions; neutral at the
/// origin of the plane.
pub const CIRCUMPLEX: [[f64; 2]; 7] = [
    [0.0, 0.0],
    [0.51, 0.81],
    [-0.27, -0.63],
    [0.59, -0.51],
    [0.60, -0.64],
    [0.35, -0.60],
    [0.67, 0.40],
];

/// The largest sample rate a page may send.
pub const MAX_RATE: u32 = 192_000;

/// The RMS under which a chunk's audio counts as silent (-40 dBFS).
pub const SILENCE_RMS: f32 = 0.01;

/// One chunk as the page sends it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PageChunk {
    /// The page's id.
    pub page: String,
    /// The page's count of chunks, from 1.
    pub chunk: u64,
    /// The face found in the chunk's frame, if any.
    #[serde(default)]
    pub face: Option<PageFace>,
    /// The chunk's audio, if the page has a microphone.
    #[serde(default)]
    pub audio: Option<PageAudio>,
    /// The camera's frame at the chunk's end, a base64 JPEG, if the page
    /// has a camera.
    #[serde(default)]
    pub frame: Option<String>,
}

/// A face as the page sends it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PageFace {
    /// The detector's score, in [0, 1].
    pub score: f64,
    /// x, y, width and height, as fractions of the frame.
    #[serde(rename = "box")]
    pub bounds: [f64; 4],
    /// Each category's probability.
    pub expressions: BTreeMap<String, f64>,
    /// The face, 64 x 64 grey, as a base64 PNG.
    pub crop: String,
}

/// Audio as the page sends it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PageAudio {
    /// Samples a second.
    pub rate: u32,
    /// 16-bit little-endian samples, base64.
    pub samples: String,
}

/// A checked face.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// The detector's score.
    pub score: f32,
    /// x, y, width, height as fractions of the frame.
    pub bounds: [f32; 4],
    /// The categories' probabilities, in [`CATEGORIES`]' order, summing
    /// to 1.
    pub probabilities: [f64; 7],
    /// Their (arousal, valence) on the circumplex.
    pub affect: [f64; 2],
    /// The 64 x 64 grey crop, row after row.
    pub crop: Vec<u8>,
}

/// Checked audio.
#[derive(Clone, Debug, PartialEq)]
pub struct Audio {
    /// Samples a second.
    pub rate: u32,
    /// The samples.
    pub samples: Vec<i16>,
    /// Their root mean square, full scale 1.
    pub rms: f32,
}

impl Audio {
    /// Whether the chunk is louder than silence.
    pub fn voiced(&self) -> bool {
        self.rms >= SILENCE_RMS
    }
}

/// A checked chunk.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensed {
    /// The page's count.
    pub chunk: u64,
    /// The face, if one was found.
    pub face: Option<Face>,
    /// The audio, if the page has a microphone.
    pub audio: Option<Audio>,
    /// The camera's frame, a JPEG.
    pub frame: Option<Vec<u8>>,
}

/// The (arousal, valence) of expression probabilities: the mean of the
/// categories' positions, weighted by their probabilities.
pub fn circumplex(probabilities: &[f64; 7]) -> [f64; 2] {
    let mut av = [0.0; 2];
    for (p, at) in probabilities.iter().zip(CIRCUMPLEX) {
        av[0] += p * at[0];
        av[1] += p * at[1];
    }
    av
}

/// Checks a page's chunk: every number finite and in its range, the seven
/// probabilities present and summing to 1 (within 1%), the crop a 64 x 64
/// PNG, the audio at most 600 ms of 16-bit samples at 8 to 192 kHz. The
/// error names the field and the value.
pub fn check(chunk: &PageChunk) -> Result<Sensed, String> {
    let face = chunk.face.as_ref().map(check_face).transpose()?;
    let audio = chunk.audio.as_ref().map(check_audio).transpose()?;
    let frame = chunk.frame.as_deref().map(decode_frame).transpose()?;
    Ok(Sensed {
        chunk: chunk.chunk,
        face,
        audio,
        frame,
    })
}

/// The largest camera frame a page may send, in bytes.
pub const MAX_FRAME_BYTES: usize = 256 * 1024;

/// A base64 JPEG of at most 1920 x 1080 and [`MAX_FRAME_BYTES`] (its
/// header read, its pixels not decoded: the recording keeps it as sent).
fn decode_frame(text: &str) -> Result<Vec<u8>, String> {
    let bytes = decode_base64("frame", text, MAX_FRAME_BYTES, || {
        format!("{MAX_FRAME_BYTES} bytes")
    })?;
    let (w, h) =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes), image::ImageFormat::Jpeg)
            .into_dimensions()
            .map_err(|e| format!("field `frame`: not a JPEG ({e})"))?;
    if w == 0 || h == 0 || w > 1920 || h > 1080 {
        return Err(format!("field `frame`: {w} x {h}, not within 1920 x 1080"));
    }
    Ok(bytes)
}

fn unit(field: &str, v: f64) -> Result<f32, String> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(v as f32)
    } else {
        Err(format!("field `{field}`: {v} is not in [0, 1]"))
    }
}

fn check_face(face: &PageFace) -> Result<Face, String> {
    let score = unit("face.score", face.score)?;
    let mut bounds = [0f32; 4];
    for (i, (b, v)) in bounds.iter_mut().zip(face.bounds).enumerate() {
        *b = unit(&format!("face.box[{i}]"), v)?;
    }
    if bounds[2] <= 0.0 || bounds[3] <= 0.0 {
        return Err(format!(
            "field `face.box`: a face of {} x {} has no area",
            bounds[2], bounds[3]
        ));
    }
    if let Some(k) = face
        .expressions
        .keys()
        .find(|k| !CATEGORIES.contains(&k.as_str()))
    {
        return Err(format!(
            "field `face.expressions`: {k:?} is not one of {}",
            CATEGORIES.join(", ")
        ));
    }
    let mut probabilities = [0.0; 7];
    for (p, name) in probabilities.iter_mut().zip(CATEGORIES) {
        let v = *face
            .expressions
            .get(name)
            .ok_or_else(|| format!("field `face.expressions.{name}` is missing"))?;
        *p = f64::from(unit(&format!("face.expressions.{name}"), v)?);
    }
    let sum: f64 = probabilities.iter().sum();
    if !(0.99..=1.01).contains(&sum) {
        return Err(format!(
            "field `face.expressions`: the probabilities sum to {sum}, not 1"
        ));
    }
    for p in &mut probabilities {
        *p /= sum;
    }
    Ok(Face {
        score,
        bounds,
        affect: circumplex(&probabilities),
        probabilities,
        crop: decode_crop(&face.crop)?,
    })
}

/// Field `field`'s base64 bytes, refused before decoding where its text
/// holds more than `most` bytes (`more` says what that limit is).
fn decode_base64(
    field: &str,
    text: &str,
    most: usize,
    more: impl FnOnce() -> String,
) -> Result<Vec<u8>, String> {
    if text.len() > most.div_ceil(3) * 4 + 4 {
        return Err(format!(
            "field `{field}`: {} characters, more than {}",
            text.len(),
            more()
        ));
    }
    base64::engine::general_purpose::STANDARD
        .decode(text)
        .map_err(|e| format!("field `{field}`: not base64 ({e})"))
}

/// A base64 PNG of exactly 64 x 64, as grey values (its size read from
/// its header before its pixels are decoded).
fn decode_crop(text: &str) -> Result<Vec<u8>, String> {
    use image::ImageDecoder as _;
    // A 64 x 64 PNG, even uncompressed RGBA, is under 20 KiB.
    let bytes = decode_base64("face.crop", text, 64 * 1024, || {
        "a 64 x 64 PNG needs".to_owned()
    })?;
    let not_png = |e: image::ImageError| format!("field `face.crop`: not a PNG ({e})");
    let decoder =
        image::codecs::png::PngDecoder::new(std::io::Cursor::new(&bytes)).map_err(not_png)?;
    let (w, h) = decoder.dimensions();
    if (w as usize, h as usize) != (FACE_SIDE, FACE_SIDE) {
        return Err(format!(
            "field `face.crop`: {w} x {h}, not {FACE_SIDE} x {FACE_SIDE}"
        ));
    }
    let image = image::DynamicImage::from_decoder(decoder).map_err(not_png)?;
    Ok(image.into_luma8().into_raw())
}

fn check_audio(audio: &PageAudio) -> Result<Audio, String> {
    if !(8_000..=MAX_RATE).contains(&audio.rate) {
        return Err(format!(
            "field `audio.rate`: {} is not between 8000 and {MAX_RATE}",
            audio.rate
        ));
    }
    let most = audio.rate as usize * 6 / 10;
    let bytes = decode_base64("audio.samples", &audio.samples, most * 2, || {
        format!("600 ms at {} Hz", audio.rate)
    })?;
    if bytes.len() % 2 != 0 || bytes.is_empty() {
        return Err(format!(
            "field `audio.samples`: {} bytes are not a whole number of 16-bit samples",
            bytes.len()
        ));
    }
    let samples: Vec<i16> = bytes
        .chunks_exact(2)
        .map(|b| i16::from_le_bytes([b[0], b[1]]))
        .collect();
    if samples.len() > most {
        return Err(format!(
            "field `audio.samples`: {} samples, more than 600 ms at {} Hz",
            samples.len(),
            audio.rate
        ));
    }
    let energy: f64 = samples
        .iter()
        .map(|&s| (f64::from(s) / 32768.0).powi(2))
        .sum();
    Ok(Audio {
        rate: audio.rate,
        rms: (energy / samples.len() as f64).sqrt() as f32,
        samples,
    })
}

/// How the robot perceives a chunk's face and voice (`study.live-perception`).
pub enum Perceiver {
    /// The expression net's arousal-valence, through the Perception-GWR's
    /// prototype labelled nearest ([`feature_for`]); a chunk needs a face.
    Expressions,
    /// The scenario's MCCNN on the face's crop and the chunk's audio; a
    /// chunk needs a face and a voice.
    Mccnn(Box<MccnnPerceiver>),
}

impl Perceiver {
    /// The chunk's 200-d feature for the robot's Perception-GWR, or `None`
    /// for a missing chunk.
    pub fn feature(&self, model: &PerceptionModel<f32>, sensed: &Sensed) -> Option<Vec<f64>> {
        match self {
            Perceiver::Expressions => sensed
                .face
                .as_ref()
                .and_then(|f| feature_for(model, f.affect)),
            Perceiver::Mccnn(m) => m.feature(sensed),
        }
    }

    /// The name in scenarios.
    pub fn name(&self) -> &'static str {
        match self {
            Perceiver::Expressions => "expressions",
            Perceiver::Mccnn(_) => "mccnn",
        }
    }
}

/// The MCCNN on live chunks: the face's 64 x 64 grey crop (as the face
/// channel's mean face of one frame) and the audio through the front end
/// (resampled to 16 kHz, the 64 x 65 log-Mel spectrogram), fused into the
/// 200-d feature, as the media experiment's clips are.
pub struct MccnnPerceiver {
    net: crate::learning::mccnn::train::Mccnn,
    mel: affcore_components::media::MelSpectrogram,
}

impl MccnnPerceiver {
    /// The MCCNN of `model`, on the CPU.
    pub fn new(model: crate::learning::mccnn::file::Model) -> MccnnPerceiver {
        MccnnPerceiver {
            net: crate::learning::mccnn::train::Mccnn::new(model),
            mel: affcore_components::media::MelSpectrogram::new(),
        }
    }

    /// The fused feature of a chunk with a face and a voice (louder than
    /// silence); `None` otherwise (a missing chunk, as the recordings name
    /// it).
    pub fn feature(&self, sensed: &Sensed) -> Option<Vec<f64>> {
        use affcore_components::media::{CHUNK_SAMPLES, SAMPLE_RATE, resample};
        let (face, audio) = (sensed.face.as_ref()?, sensed.audio.as_ref()?);
        if !audio.voiced() {
            return None;
        }
        let grey: Vec<f32> = face.crop.iter().map(|&v| f32::from(v) / 255.0).collect();
        let samples: Vec<f32> = audio
            .samples
            .iter()
            .map(|&s| f32::from(s) / 32768.0)
            .collect();
        let mut at16k = resample(&samples, audio.rate, SAMPLE_RATE);
        at16k.truncate(CHUNK_SAMPLES);
        let spectrogram = self.mel.chunk(&at16k);
        let predicted = self
            .net
            .predict([(Some(grey.as_slice()), Some(spectrogram.as_slice()))]);
        (predicted.features.len() == FEATURE_DIM)
            .then(|| predicted.features.iter().map(|&v| f64::from(v)).collect())
    }
}

/// The chunk's feature for arousal-valence `affect`: the weight of the
/// Perception-GWR neuron whose label is nearest it (the first of equals).
pub fn feature_for(model: &PerceptionModel<f32>, affect: [f64; 2]) -> Option<Vec<f64>> {
    let network = &model.network;
    if network.label_dim() != 2 || network.dim() != FEATURE_DIM {
        return None;
    }
    let mut best: Option<(u32, f64)> = None;
    for i in 0..network.len() as u32 {
        let l = network.label(i);
        let d = (f64::from(l[0]) - affect[0]).powi(2) + (f64::from(l[1]) - affect[1]).powi(2);
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| network.weight(i).iter().map(|&w| f64::from(w)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(side: u32, value: u8) -> String {
        use image::ImageEncoder as _;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                &vec![value; (side * side) as usize],
                side,
                side,
                image::ExtendedColorType::L8,
            )
            .expect("encodes");
        base64::engine::general_purpose::STANDARD.encode(out)
    }

    fn face(expressions: &[(&str, f64)]) -> PageFace {
        PageFace {
            score: 0.9,
            bounds: [0.25, 0.2, 0.4, 0.5],
            expressions: expressions
                .iter()
                .map(|(k, v)| ((*k).to_owned(), *v))
                .collect(),
            crop: png(64, 128),
        }
    }

    fn all(p: [f64; 7]) -> Vec<(&'static str, f64)> {
        CATEGORIES.into_iter().zip(p).collect()
    }

    fn chunk(face: Option<PageFace>, audio: Option<PageAudio>) -> PageChunk {
        PageChunk {
            page: "p".into(),
            chunk: 1,
            face,
            audio,
            frame: None,
        }
    }

    #[test]
    fn a_camera_frame_is_a_jpeg_within_bounds() {
        use image::ImageEncoder as _;
        let jpeg = |w: u32, h: u32| {
            let mut out = Vec::new();
            image::codecs::jpeg::JpegEncoder::new(&mut out)
                .write_image(
                    &vec![90u8; (w * h * 3) as usize],
                    w,
                    h,
                    image::ExtendedColorType::Rgb8,
                )
                .expect("encodes");
            out
        };
        let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD.encode(b);
        let small = jpeg(32, 24);
        let with = |frame: String| PageChunk {
            frame: Some(frame),
            ..chunk(None, None)
        };
        assert_eq!(check(&with(b64(&small))).expect("valid").frame, Some(small));
        for (frame, needle) in [
            (b64(&jpeg(1921, 8)), "1921 x 8"),
            (png(64, 1), "not a JPEG"),
            ("%".into(), "not base64"),
            ("A".repeat(400_000), "more than"),
        ] {
            let e = check(&with(frame)).expect_err("refused");
            assert!(
                e.contains("field `frame`") && e.contains(needle),
                "{e:?} lacks {needle:?}"
            );
        }
    }

    #[test]
    fn a_sure_expression_sits_where_russell_and_mehrabian_put_it() {
        for (i, at) in CIRCUMPLEX.iter().enumerate() {
            let mut p = [0.0; 7];
            p[i] = 1.0;
            assert_eq!(circumplex(&p), *at, "{}", CATEGORIES[i]);
        }
        // Happy is pleasant and aroused, sad unpleasant and calm, the
        // others of the six unpleasant or aroused as the table has them.
        assert!(CIRCUMPLEX[1][0] > 0.0 && CIRCUMPLEX[1][1] > 0.0);
        assert!(CIRCUMPLEX[2][0] < 0.0 && CIRCUMPLEX[2][1] < 0.0);
        // A blend is the weighted mean.
        let mut p = [0.0; 7];
        p[1] = 0.5;
        p[2] = 0.5;
        let av = circumplex(&p);
        assert!((av[0] - 0.12).abs() < 1e-12 && (av[1] - 0.09).abs() < 1e-12);
    }

    #[test]
    fn a_checked_face_has_its_crop_its_probabilities_and_their_affect() {
        let mut p = [0.0; 7];
        p[1] = 0.8;
        p[0] = 0.2;
        let sensed = check(&chunk(Some(face(&all(p))), None)).expect("valid");
        let f = sensed.face.expect("a face");
        assert_eq!(f.crop.len(), FACE_SIDE * FACE_SIDE);
        assert!(f.crop.iter().all(|&v| v == 128));
        assert!((f.affect[0] - 0.8 * 0.51).abs() < 1e-9);
        assert!((f.affect[1] - 0.8 * 0.81).abs() < 1e-9);
        assert!(sensed.audio.is_none());
    }

    #[test]
    fn malformed_faces_are_refused_naming_the_field() {
        let mut p = [0.0; 7];
        p[0] = 1.0;
        let cases: Vec<(PageFace, &str)> = vec![
            (
                PageFace {
                    score: f64::NAN,
                    ..face(&all(p))
                },
                "face.score",
            ),
            (
                PageFace {
                    bounds: [0.0, 0.0, 0.0, 0.5],
                    ..face(&all(p))
                },
                "face.box",
            ),
            (
                PageFace {
                    bounds: [0.0, 1.5, 0.2, 0.5],
                    ..face(&all(p))
                },
                "face.box[1]",
            ),
            (face(&all(p)[..6]), "face.expressions.surprised"),
            (
                face(&[all(p).as_slice(), &[("contempt", 0.0)]].concat()),
                "\"contempt\"",
            ),
            (face(&all([0.5; 7])), "sum to 3.5"),
            (
                PageFace {
                    crop: png(32, 0),
                    ..face(&all(p))
                },
                "32 x 32",
            ),
            (
                PageFace {
                    crop: "not base64!".into(),
                    ..face(&all(p))
                },
                "face.crop",
            ),
            (
                PageFace {
                    crop: "A".repeat(200_000),
                    ..face(&all(p))
                },
                "more than a 64 x 64 PNG",
            ),
        ];
        for (f, needle) in cases {
            let e = check(&chunk(Some(f), None)).expect_err("refused");
            assert!(e.contains(needle), "{e:?} lacks {needle:?}");
        }
    }

    #[test]
    fn audio_is_checked_and_measured() {
        let samples: Vec<u8> = (0..8000)
            .flat_map(|i| (if i % 2 == 0 { 16384i16 } else { -16384 }).to_le_bytes())
            .collect();
        let b64 = base64::engine::general_purpose::STANDARD.encode(&samples);
        let a = check(&chunk(
            None,
            Some(PageAudio {
                rate: 16_000,
                samples: b64.clone(),
            }),
        ))
        .expect("valid")
        .audio
        .expect("audio");
        assert_eq!(a.samples.len(), 8000);
        assert!((a.rms - 0.5).abs() < 1e-6 && a.voiced());
        let silent = base64::engine::general_purpose::STANDARD.encode([0u8; 200]);
        let quiet = check(&chunk(
            None,
            Some(PageAudio {
                rate: 16_000,
                samples: silent,
            }),
        ))
        .expect("valid");
        assert!(!quiet.audio.expect("audio").voiced());
        for (rate, samples, needle) in [
            (4_000, b64.clone(), "audio.rate"),
            (10_000, b64.clone(), "more than 600 ms"),
            (16_000, "AA==".to_owned(), "whole number"),
            (16_000, "%%".to_owned(), "not base64"),
        ] {
            let e = check(&chunk(None, Some(PageAudio { rate, samples }))).expect_err("refused");
            assert!(e.contains(needle), "{e:?} lacks {needle:?}");
        }
    }

    #[test]
    fn the_mccnn_perceives_a_chunk_with_a_face_and_a_voice_only() {
        use crate::learning::mccnn::network::Architecture;
        let perceiver = MccnnPerceiver::new(crate::learning::mccnn::train::untrained(
            Architecture::default(),
            3,
        ));
        let tone = |amplitude: f64, rate: u32| {
            let bytes: Vec<u8> = (0..rate / 2)
                .flat_map(|i| {
                    {
                        let t = f64::from(i) / f64::from(rate);
                        ((t * 440.0 * std::f64::consts::TAU).sin() * amplitude) as i16
                    }
                    .to_le_bytes()
                })
                .collect();
            PageAudio {
                rate,
                samples: base64::engine::general_purpose::STANDARD.encode(bytes),
            }
        };
        let mut p = [0.0; 7];
        p[0] = 1.0;
        let sensed =
            |face: Option<PageFace>, audio| check(&chunk(face, Some(audio))).expect("valid");
        let f = perceiver
            .feature(&sensed(Some(face(&all(p))), tone(8000.0, 48_000)))
            .expect("a face and a voice");
        assert_eq!(f.len(), FEATURE_DIM);
        assert!(f.iter().all(|v| v.is_finite()));
        // Another voice, another feature; the same chunk, the same one.
        let g = perceiver
            .feature(&sensed(Some(face(&all(p))), tone(8000.0, 22_050)))
            .expect("a face and a voice");
        assert_ne!(f, g);
        assert_eq!(
            Some(&f),
            perceiver
                .feature(&sensed(Some(face(&all(p))), tone(8000.0, 48_000)))
                .as_ref()
        );
        // Silence, or no face: a missing chunk.
        assert_eq!(
            perceiver.feature(&sensed(Some(face(&all(p))), tone(10.0, 48_000))),
            None
        );
        assert_eq!(perceiver.feature(&sensed(None, tone(8000.0, 48_000))), None);
    }

    #[test]
    fn the_feature_is_the_prototype_labelled_nearest_the_affect() {
        let first: Vec<f32> = (0..FEATURE_DIM).map(|d| d as f32).collect();
        let second: Vec<f32> = (0..FEATURE_DIM).map(|d| (2000 + d) as f32).collect();
        let mut network = affcore_gwr::Network::from_seeds(
            affcore_gwr::GwrParams::reference(),
            2,
            &first,
            &second,
        )
        .expect("seeds");
        network.set_label(0, &[0.5, 0.5]);
        network.set_label(1, &[0.6, -0.6]);
        let model = PerceptionModel {
            network,
            readout: affcore_components::perception::Readout {
                weights: vec![0.0; 2 * FEATURE_DIM],
                bias: [0.0; 2],
            },
        };
        let f = feature_for(&model, [0.55, -0.5]).expect("a feature");
        assert_eq!(f[0], 2000.0);
        let f = feature_for(&model, [0.4, 0.6]).expect("a feature");
        assert_eq!(f[1], 1.0);
    }
}
