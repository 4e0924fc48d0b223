//! The MCCNN's layers on burn (Flex CPU backend), after the paper's section
//! "The MCCNN Network":
//!
//! - **Face channel** on a 64 x 64 grey mean face: conv 9 x 9 (ReLU) +
//!   2 x 2 max-pool -> conv 7 x 7 with shunting inhibition + 2 x 2 max-pool
//!   -> FC 512 (ReLU).
//! - **Audio channel** on a 64 x 65 log-Mel spectrogram (bins x frames):
//!   conv 9 x 10 (ReLU) + pool -> conv 7 x 7 (ReLU) + pool -> FC 512 (ReLU).
//! - **Fusion:** the two 512-unit layers concatenated (1,024) -> FC 200
//!   (ReLU): the fused feature the Perception-GWR prototypes -> a 2-unit
//!   linear output (arousal, valence).
//!
//! What the paper leaves open, chosen here:
//! - Filters: 8 in the first and 16 in the second layer of each channel
//!   (the `filters` of [`Architecture`]). Both channels end in 16 maps of
//!   11 x 11 (64 -> 56 -> 28 -> 22 -> 11 for the face; 64 x 65 -> 56 x 56
//!   -> 28 -> 22 -> 11 for the audio), so each FC 512 sees 1,936 values.
//! - **Shunting inhibition** (Fregnac et al.): the second face layer has an
//!   excitatory and an inhibitory convolution of the same input, and each
//!   unit is `relu(E) / (1 + relu(I))`: the inhibitory field divides the
//!   excitatory response, which makes it robust to the contrast and
//!   geometry changes that scale both.
//! - ReLU everywhere but the output, valid convolutions, He-uniform
//!   weights, zero biases.
//! - **One channel alone:** a missing modality contributes zeros where its
//!   512 units would be. Training shows the network such chunks on purpose
//!   (modality dropout), so that either channel alone still reads affect.
//!
//! The parameters are plain 1-d tensors in a fixed order
//! ([`Architecture::parameters`]) that the forward pass reshapes; the same
//! list is what the model file stores and what the optimiser updates.

use burn::prelude::*;
use burn::tensor::TensorData;
use burn::tensor::module::{conv2d, max_pool2d};
use burn::tensor::ops::{ConvOptions, MaxPoolOptions};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use affcore_components::media::{FACE_SIDE, FRAMES, MEL_BINS};
use affcore_components::perception::{FEATURE_DIM, Readout, unit};

/// Units of each channel's fully connected layer.
pub const CHANNEL_UNITS: usize = 512;
/// Values of one face input (64 x 64).
pub const FACE_VALUES: usize = FACE_SIDE * FACE_SIDE;
/// Values of one audio input (64 Mel bins x 65 frames).
pub const AUDIO_VALUES: usize = MEL_BINS * FRAMES;

/// The filter counts: what the paper leaves open.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Architecture {
    /// Filters of the face channel's two conv layers.
    pub face_filters: [usize; 2],
    /// Filters of the audio channel's two conv layers.
    pub audio_filters: [usize; 2],
}

impl Default for Architecture {
    fn default() -> Self {
        Architecture {
            face_filters: [8, 16],
            audio_filters: [8, 16],
        }
    }
}

/// Side of the maps after the second pool (both channels).
const POOLED: usize = 11;

/// Which parameter, in [`Architecture::parameters`] order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum P {
    FaceConv1W,
    FaceConv1B,
    FaceExcW,
    FaceExcB,
    FaceInhW,
    FaceInhB,
    FaceFcW,
    FaceFcB,
    AudioConv1W,
    AudioConv1B,
    AudioConv2W,
    AudioConv2B,
    AudioFcW,
    AudioFcB,
    FusionW,
    FusionB,
    OutputW,
    OutputB,
}

/// One named parameter: its shape and fan-in (0 for biases).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParameterShape {
    /// Name in the model file (`face.conv1.weight`, ...).
    pub name: &'static str,
    /// Shape (conv weights [out, in, h, w]; FC weights [in, out]).
    pub shape: Vec<usize>,
    /// Inputs per unit, for the initialisation; 0 for a bias.
    pub fan_in: usize,
}

impl ParameterShape {
    /// Values it holds.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }
    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Architecture {
    /// Checks the filter counts (1 to 256 each).
    pub fn validate(&self) -> Result<(), String> {
        for (name, f) in [
            ("face-filters", self.face_filters),
            ("audio-filters", self.audio_filters),
        ] {
            if f.iter().any(|&n| n == 0 || n > 256) {
                return Err(format!("`{name}` = {f:?}: each must lie in 1..=256"));
            }
        }
        Ok(())
    }

    /// Every parameter, in the order the model file and the optimiser use.
    pub fn parameters(&self) -> Vec<ParameterShape> {
        let [f1, f2] = self.face_filters;
        let [a1, a2] = self.audio_filters;
        let p = |name, shape: Vec<usize>, fan_in| ParameterShape {
            name,
            shape,
            fan_in,
        };
        let face_flat = f2 * POOLED * POOLED;
        let audio_flat = a2 * POOLED * POOLED;
        vec![
            p("face.conv1.weight", vec![f1, 1, 9, 9], 81),
            p("face.conv1.bias", vec![f1], 0),
            p("face.excitatory.weight", vec![f2, f1, 7, 7], f1 * 49),
            p("face.excitatory.bias", vec![f2], 0),
            p("face.inhibitory.weight", vec![f2, f1, 7, 7], f1 * 49),
            p("face.inhibitory.bias", vec![f2], 0),
            p("face.fc.weight", vec![face_flat, CHANNEL_UNITS], face_flat),
            p("face.fc.bias", vec![CHANNEL_UNITS], 0),
            p("audio.conv1.weight", vec![a1, 1, 9, 10], 90),
            p("audio.conv1.bias", vec![a1], 0),
            p("audio.conv2.weight", vec![a2, a1, 7, 7], a1 * 49),
            p("audio.conv2.bias", vec![a2], 0),
            p(
                "audio.fc.weight",
                vec![audio_flat, CHANNEL_UNITS],
                audio_flat,
            ),
            p("audio.fc.bias", vec![CHANNEL_UNITS], 0),
            p(
                "fusion.weight",
                vec![2 * CHANNEL_UNITS, FEATURE_DIM],
                2 * CHANNEL_UNITS,
            ),
            p("fusion.bias", vec![FEATURE_DIM], 0),
            p("output.weight", vec![FEATURE_DIM, 2], FEATURE_DIM),
            p("output.bias", vec![2], 0),
        ]
    }

    /// Fresh parameters from `seed`: He-uniform weights
    /// (U(-sqrt(6 / fan_in), +sqrt(6 / fan_in))), the output layer's
    /// Glorot-like U(-1 / sqrt(fan_in), +), zero biases.
    pub fn initialise(&self, seed: u64) -> Vec<Vec<f32>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.parameters()
            .iter()
            .map(|p| {
                if p.fan_in == 0 {
                    return vec![0.0; p.len()];
                }
                let k = if p.name == "output.weight" {
                    1.0 / (p.fan_in as f64).sqrt()
                } else {
                    (6.0 / p.fan_in as f64).sqrt()
                };
                (0..p.len())
                    .map(|_| (k * (2.0 * unit(&mut rng) - 1.0)) as f32)
                    .collect()
            })
            .collect()
    }

    /// Multiply-adds of one chunk through both channels and the fusion.
    pub fn multiply_adds(&self) -> u64 {
        let [f1, f2] = self.face_filters.map(|v| v as u64);
        let [a1, a2] = self.audio_filters.map(|v| v as u64);
        let units = CHANNEL_UNITS as u64;
        let flat = (POOLED * POOLED) as u64;
        let face = 56 * 56 * 81 * f1 + 2 * 22 * 22 * 49 * f1 * f2 + flat * f2 * units;
        let audio = 56 * 56 * 90 * a1 + 22 * 22 * 49 * a1 * a2 + flat * a2 * units;
        face + audio + 2 * units * FEATURE_DIM as u64 + FEATURE_DIM as u64 * 2
    }
}

/// Input normalisation: `(x - mean) / std` for each modality, from the
/// training chunks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Normalisation {
    /// Mean and standard deviation of the face pixels.
    pub face: [f32; 2],
    /// Mean and standard deviation of the log-Mel values.
    pub audio: [f32; 2],
}

impl Default for Normalisation {
    fn default() -> Self {
        Normalisation {
            face: [0.0, 1.0],
            audio: [0.0, 1.0],
        }
    }
}

/// A batch of chunks as the network takes them: per chunk a face and an
/// audio input (row-major, already normalised), each present or not.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// `n` x [`FACE_VALUES`] (zeros where absent).
    pub face: Vec<f32>,
    /// `n` x [`AUDIO_VALUES`] (zeros where absent).
    pub audio: Vec<f32>,
    /// Per chunk: 1 when the face is present, 0 otherwise.
    pub face_mask: Vec<f32>,
    /// Per chunk: 1 when the audio is present, 0 otherwise.
    pub audio_mask: Vec<f32>,
}

impl Batch {
    /// Chunks in the batch.
    pub fn len(&self) -> usize {
        self.face_mask.len()
    }
    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.face_mask.is_empty()
    }

    /// Appends one chunk; `None` marks a missing modality. Values are
    /// normalised with `norm` on the way in.
    pub fn push(&mut self, face: Option<&[f32]>, audio: Option<&[f32]>, norm: &Normalisation) {
        let add =
            |dst: &mut Vec<f32>, mask: &mut Vec<f32>, src: Option<&[f32]>, n, [m, s]: [f32; 2]| {
                match src {
                    Some(v) => {
                        dst.extend(v.iter().map(|x| (x - m) / s));
                        mask.push(1.0);
                    }
                    None => {
                        dst.extend(std::iter::repeat_n(0.0, n));
                        mask.push(0.0);
                    }
                }
            };
        add(
            &mut self.face,
            &mut self.face_mask,
            face,
            FACE_VALUES,
            norm.face,
        );
        add(
            &mut self.audio,
            &mut self.audio_mask,
            audio,
            AUDIO_VALUES,
            norm.audio,
        );
    }
}

/// The parameters as tensors on a device (with gradients when training).
pub struct Net {
    arch: Architecture,
    /// The 1-d parameter tensors, in [`Architecture::parameters`] order.
    pub params: Vec<Tensor<1>>,
}

/// What the forward pass gives for a batch.
pub struct Forward {
    /// The fused 200-d features `[n, 200]`.
    pub features: Tensor<2>,
    /// Arousal-valence `[n, 2]`.
    pub affect: Tensor<2>,
}

fn valid_conv(x: Tensor<4>, w: Tensor<4>, b: Tensor<1>) -> Tensor<4> {
    conv2d(x, w, Some(b), ConvOptions::new([1, 1], [0, 0], [1, 1], 1))
}

fn pool(x: Tensor<4>) -> Tensor<4> {
    max_pool2d(x, MaxPoolOptions::new([2, 2]))
}

impl Net {
    /// The parameters `values` on `device`; `train` makes them leaves that
    /// keep gradients.
    pub fn new(arch: Architecture, values: &[Vec<f32>], device: &Device, train: bool) -> Net {
        let params = values
            .iter()
            .map(|v| {
                let t = Tensor::<1>::from_data(TensorData::new(v.clone(), [v.len()]), device);
                if train { t.require_grad() } else { t }
            })
            .collect();
        Net { arch, params }
    }

    fn p1(&self, p: P) -> Tensor<1> {
        self.params[p as usize].clone()
    }

    fn p2(&self, p: P, shape: [usize; 2]) -> Tensor<2> {
        self.params[p as usize].clone().reshape(shape)
    }

    fn p4(&self, p: P, shape: [usize; 4]) -> Tensor<4> {
        self.params[p as usize].clone().reshape(shape)
    }

    fn face(&self, x: Tensor<4>) -> Tensor<2> {
        let [f1, f2] = self.arch.face_filters;
        let n = x.dims()[0];
        let x = valid_conv(
            x,
            self.p4(P::FaceConv1W, [f1, 1, 9, 9]),
            self.p1(P::FaceConv1B),
        );
        let x = pool(x.clamp_min(0.0));
        let e = valid_conv(
            x.clone(),
            self.p4(P::FaceExcW, [f2, f1, 7, 7]),
            self.p1(P::FaceExcB),
        );
        let i = valid_conv(
            x,
            self.p4(P::FaceInhW, [f2, f1, 7, 7]),
            self.p1(P::FaceInhB),
        );
        let x = pool(e.clamp_min(0.0) / (i.clamp_min(0.0) + 1.0));
        let flat = f2 * POOLED * POOLED;
        let x = x.reshape([n, flat]);
        (x.matmul(self.p2(P::FaceFcW, [flat, CHANNEL_UNITS]))
            + self.p1(P::FaceFcB).unsqueeze::<2>())
        .clamp_min(0.0)
    }

    fn audio(&self, x: Tensor<4>) -> Tensor<2> {
        let [a1, a2] = self.arch.audio_filters;
        let n = x.dims()[0];
        let x = valid_conv(
            x,
            self.p4(P::AudioConv1W, [a1, 1, 9, 10]),
            self.p1(P::AudioConv1B),
        );
        let x = pool(x.clamp_min(0.0));
        let x = valid_conv(
            x,
            self.p4(P::AudioConv2W, [a2, a1, 7, 7]),
            self.p1(P::AudioConv2B),
        );
        let x = pool(x.clamp_min(0.0));
        let flat = a2 * POOLED * POOLED;
        let x = x.reshape([n, flat]);
        (x.matmul(self.p2(P::AudioFcW, [flat, CHANNEL_UNITS]))
            + self.p1(P::AudioFcB).unsqueeze::<2>())
        .clamp_min(0.0)
    }

    /// The forward pass. A channel whose mask is 0 for every chunk is not
    /// computed at all (zeros stand in for it).
    pub fn forward(&self, batch: &Batch, device: &Device) -> Forward {
        let n = batch.len();
        let mask = |m: &[f32]| Tensor::<2>::from_data(TensorData::new(m.to_vec(), [n, 1]), device);
        let zeros = || Tensor::<2>::zeros([n, CHANNEL_UNITS], device);
        let face = if batch.face_mask.iter().any(|&m| m > 0.0) {
            let x = Tensor::<4>::from_data(
                TensorData::new(batch.face.clone(), [n, 1, FACE_SIDE, FACE_SIDE]),
                device,
            );
            self.face(x) * mask(&batch.face_mask)
        } else {
            zeros()
        };
        let audio = if batch.audio_mask.iter().any(|&m| m > 0.0) {
            let x = Tensor::<4>::from_data(
                TensorData::new(batch.audio.clone(), [n, 1, MEL_BINS, FRAMES]),
                device,
            );
            self.audio(x) * mask(&batch.audio_mask)
        } else {
            zeros()
        };
        let joint = Tensor::cat(vec![face, audio], 1);
        let features = (joint.matmul(self.p2(P::FusionW, [2 * CHANNEL_UNITS, FEATURE_DIM]))
            + self.p1(P::FusionB).unsqueeze::<2>())
        .clamp_min(0.0);
        let affect = features
            .clone()
            .matmul(self.p2(P::OutputW, [FEATURE_DIM, 2]))
            + self.p1(P::OutputB).unsqueeze::<2>();
        Forward { features, affect }
    }
}

/// The 2-unit output layer as a [`Readout`] (arousal-valence = W f + c),
/// the form the Perception-GWR's labelling takes.
pub fn readout(arch: &Architecture, values: &[Vec<f32>]) -> Readout {
    let _ = arch;
    let w = &values[P::OutputW as usize];
    let b = &values[P::OutputB as usize];
    // Stored [200, 2] (inputs x outputs); the readout is row-major 2 x 200.
    let mut weights = vec![0.0; 2 * FEATURE_DIM];
    for i in 0..FEATURE_DIM {
        weights[i] = f64::from(w[i * 2]);
        weights[FEATURE_DIM + i] = f64::from(w[i * 2 + 1]);
    }
    Readout {
        weights,
        bias: [f64::from(b[0]), f64::from(b[1])],
    }
}

/// A tensor's values.
pub fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}
