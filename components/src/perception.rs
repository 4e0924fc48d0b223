//! Synthetic perception: a seeded feature space that renders arousal-valence
//! into 200-d fused features, per-person variation, and the linear readout
//! (the MCCNN's 2-unit output layer) fitted by least squares.
//!
//! The feature space stands in for the MCCNN's 200-unit fused layer when no
//! media are used. It is fixed by its seed and deliberately not linear in
//! arousal-valence, so that a linear readout recovers affect well but not
//! perfectly and a Perception-GWR has real prototyping to do. Feature k of a
//! person's expression of (a, v) is
//!
//! ```text
//! f_k = s ( tanh( sum_j M_kj cos(w_j . z + b_j) + L_k . z + o_k ) + sigma e_k )
//! z   = g (a, v)
//! ```
//!
//! with J = 48 random Fourier components (frequencies w_j ~ N(0, 1.5^2 I),
//! phases b_j ~ U[0, 2 pi), mixing M_kj ~ N(0, 1/J)), a linear part
//! L_k ~ N(0, 0.5^2 I) that carries most of the affect, and per person an
//! offset o (N(0, 0.15^2) per feature: how this person's face and voice
//! differ from others'), an expressiveness g (U[0.6, 1.2]: how strongly the
//! person shows affect) and a noise level sigma (U[0.02, 0.08]); s is
//! [`ACTIVATION_SCALE`]. Arousal and valence lie in [-1, 1], as in the paper.
//!
//! [`FeatureSpace::render`] draws e_k with rand_distr's ziggurat and takes
//! tanh from a vectorised kernel ([`crate::fastmath::tanh`], within a few
//! units in the last place of libm's); the mixing sums are libm-free and
//! unchanged. [`FeatureSpace::render_libm`] is the renderer it replaced
//! (Box-Muller noise, libm's tanh), kept as the reference the
//! distribution checks compare it with (`examples/stimuli_ks.rs`).

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

use crate::synth::derive_seed;

/// Dimension of the fused feature (the MCCNN's 200-unit layer).
pub const FEATURE_DIM: usize = 200;
/// Random Fourier components of the feature space.
const COMPONENTS: usize = 48;
/// Overall scale s of the activations. At 0.25 one person's expression noise
/// (a distance of about 0.1 to 0.3 between two renderings of the same affect)
/// lies below the Perception-GWR's insertion distance ln 2 = 0.69 (a_T 0.5),
/// while a change of affect or of person lies above it, so the map
/// prototypes affect and people rather than noise.
pub const ACTIVATION_SCALE: f64 = 0.25;

/// Uniform in [0, 1) from 53 random bits.
pub fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw (Box-Muller, one of the pair).
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2) = (1.0 - unit(rng), unit(rng));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A standard normal draw by rand_distr's ziggurat (most draws one 64-bit
/// word): the renderer's noise.
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// What one rendering combines: g (a, v), cos(w_j . z + b_j), the person
/// and the noise draws.
struct Expression<'a> {
    z: [f64; 2],
    basis: [f64; COMPONENTS],
    person: &'a Person,
    noise: [f64; FEATURE_DIM],
}

/// The fixed map from arousal-valence to features.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureSpace {
    frequencies: Vec<[f64; 2]>,
    phases: Vec<f64>,
    /// M, row by row (FEATURE_DIM rows of COMPONENTS).
    mixing: Vec<f64>,
    /// M, column by column: what the vectorised render reads.
    columns: Vec<f64>,
    linear: Vec<[f64; 2]>,
}

/// How one person expresses affect.
#[derive(Clone, Debug, PartialEq)]
pub struct Person {
    /// Per-feature offset o.
    pub offset: Vec<f64>,
    /// Expressiveness g: how strongly affect shows.
    pub expressiveness: f64,
    /// Feature noise sigma.
    pub noise: f64,
}

impl Person {
    /// A person drawn from the seeded population.
    pub fn sample(seed: u64) -> Person {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "person"));
        Person {
            offset: (0..FEATURE_DIM).map(|_| 0.15 * normal(&mut rng)).collect(),
            expressiveness: 0.6 + 0.6 * unit(&mut rng),
            noise: 0.02 + 0.06 * unit(&mut rng),
        }
    }
}

impl FeatureSpace {
    /// The feature space of `seed`.
    pub fn new(seed: u64) -> FeatureSpace {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "feature-space"));
        let frequencies = (0..COMPONENTS)
            .map(|_| [1.5 * normal(&mut rng), 1.5 * normal(&mut rng)])
            .collect();
        let phases = (0..COMPONENTS)
            .map(|_| std::f64::consts::TAU * unit(&mut rng))
            .collect();
        let scale = 1.0 / (COMPONENTS as f64).sqrt();
        let mixing: Vec<f64> = (0..FEATURE_DIM * COMPONENTS)
            .map(|_| scale * normal(&mut rng))
            .collect();
        let columns = (0..COMPONENTS * FEATURE_DIM)
            .map(|i| mixing[(i % FEATURE_DIM) * COMPONENTS + i / FEATURE_DIM])
            .collect();
        let linear = (0..FEATURE_DIM)
            .map(|_| [0.5 * normal(&mut rng), 0.5 * normal(&mut rng)])
            .collect();
        FeatureSpace {
            frequencies,
            phases,
            mixing,
            columns,
            linear,
        }
    }

    /// Renders `person`'s expression of `av` = (arousal, valence) into `out`
    /// (200 values), drawing the noise from `rng` (one ziggurat draw per
    /// value, most of them one 64-bit word).
    pub fn render(&self, av: [f64; 2], person: &Person, rng: &mut ChaCha8Rng, out: &mut [f64]) {
        let z = [person.expressiveness * av[0], person.expressiveness * av[1]];
        let mut e = Expression {
            z,
            basis: self.basis(z),
            person,
            noise: [0.0; FEATURE_DIM],
        };
        for n in &mut e.noise {
            *n = standard_normal(rng);
        }
        let out: &mut [f64; FEATURE_DIM] = (&mut out[..FEATURE_DIM])
            .try_into()
            .expect("FEATURE_DIM values");
        #[cfg(target_arch = "x86_64")]
        if crate::fastmath::avx2() {
            // SAFETY: the running CPU has AVX2 (checked just above).
            unsafe { self.activate_avx2(&e, out) };
            return;
        }
        self.activate(&e, out);
    }

    /// cos(w_j . z + b_j), component by component.
    fn basis(&self, z: [f64; 2]) -> [f64; COMPONENTS] {
        let mut basis = [0.0; COMPONENTS];
        for ((p, w), b) in basis.iter_mut().zip(&self.frequencies).zip(&self.phases) {
            *p = (w[0] * z[0] + w[1] * z[1] + b).cos();
        }
        basis
    }

    /// [`FeatureSpace::activate`] compiled for AVX2 (the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn activate_avx2(&self, e: &Expression<'_>, out: &mut [f64; FEATURE_DIM]) {
        self.activate(e, out);
    }

    /// The features from the basis and the noise: the mixing sums column
    /// by column, every row's sum in component order from -0.0 (the sums
    /// [`FeatureSpace::mix`] gives, to the bit, 200 rows in lanes), then
    /// the activations.
    #[inline(always)]
    fn activate(&self, e: &Expression<'_>, out: &mut [f64; FEATURE_DIM]) {
        let Expression {
            z,
            basis,
            person,
            noise,
        } = e;
        let mut mixed = [-0.0; FEATURE_DIM];
        for (column, &p) in self.columns.chunks_exact(FEATURE_DIM).zip(basis) {
            for (m, &c) in mixed.iter_mut().zip(column) {
                *m += c * p;
            }
        }
        let offset = &person.offset[..FEATURE_DIM];
        let linear = &self.linear[..FEATURE_DIM];
        for k in 0..FEATURE_DIM {
            let lin = linear[k][0] * z[0] + linear[k][1] * z[1];
            let activation =
                crate::fastmath::tanh(mixed[k] + lin + offset[k]) + person.noise * noise[k];
            out[k] = ACTIVATION_SCALE * activation;
        }
    }

    /// The renderer [`FeatureSpace::render`] replaced: Box-Muller noise
    /// (one of each pair) and libm's tanh. The same affect and person give
    /// the same distribution of features; the distribution checks compare
    /// the two.
    pub fn render_libm(
        &self,
        av: [f64; 2],
        person: &Person,
        rng: &mut ChaCha8Rng,
        out: &mut [f64],
    ) {
        let z = [person.expressiveness * av[0], person.expressiveness * av[1]];
        let basis = self.basis(z);
        let mixed = self.mix(&basis);
        for (k, value) in out.iter_mut().enumerate().take(FEATURE_DIM) {
            let nonlinear = mixed[k];
            let lin = self.linear[k][0] * z[0] + self.linear[k][1] * z[1];
            let activation =
                (nonlinear + lin + person.offset[k]).tanh() + person.noise * normal(rng);
            *value = ACTIVATION_SCALE * activation;
        }
    }

    /// The mixing rows' dot products with `basis`, each summed in component
    /// order from -0.0 as `Iterator::sum` sums it, four rows at a time: four
    /// independent chains of additions keep the adder busy where one row
    /// after another waits on each addition (the same values, about a
    /// third of the time).
    fn mix(&self, basis: &[f64; COMPONENTS]) -> [f64; FEATURE_DIM] {
        const ROWS: usize = 4;
        const _: () = assert!(FEATURE_DIM.is_multiple_of(ROWS));
        let mut mixed = [0.0; FEATURE_DIM];
        let rows = self.mixing.chunks_exact(ROWS * COMPONENTS);
        for (block, out) in rows.zip(mixed.chunks_exact_mut(ROWS)) {
            let mut acc = [-0.0; ROWS];
            for (c, &p) in basis.iter().enumerate() {
                for (r, acc) in acc.iter_mut().enumerate() {
                    *acc += block[r * COMPONENTS + c] * p;
                }
            }
            out.copy_from_slice(&acc);
        }
        mixed
    }
}

/// The MCCNN's 2-unit linear output layer: arousal-valence = W f + c.
#[derive(Clone, Debug, PartialEq)]
pub struct Readout {
    /// Row-major 2 x dim weights.
    pub weights: Vec<f64>,
    /// Biases (arousal, valence).
    pub bias: [f64; 2],
}

/// Why a readout cannot be fitted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReadoutError {
    /// Features and labels disagree in number, or there are none.
    #[error("{features} feature vectors but {labels} labels")]
    Mismatch {
        /// Feature vectors.
        features: usize,
        /// Labels.
        labels: usize,
    },
    /// The normal equations are singular even with the ridge term.
    #[error("the least-squares system is singular; add a ridge term")]
    Singular,
}

impl Readout {
    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.weights.len() / 2
    }

    /// Arousal-valence of a feature vector (any precision).
    pub fn apply<F: affcore_gwr::Real>(&self, feature: &[F]) -> [f64; 2] {
        let [av] = self.apply_each([feature]);
        av
    }

    /// Arousal-valence of `N` feature vectors of one length (a network's
    /// rows) at once. For each, both rows in one pass: two chains of
    /// additions, each in feature order from -0.0 as `Iterator::sum` sums
    /// it, so the values are those of one row after the other; the
    /// vectors' chains are interleaved, so that none waits on another.
    /// Vectors of different lengths are all read as long as the shortest.
    #[inline(always)]
    pub fn apply_each<F: affcore_gwr::Real, const N: usize>(
        &self,
        features: [&[F]; N],
    ) -> [[f64; 2]; N] {
        let (arousal, valence) = self.weights.split_at(self.dim());
        let dim = features.iter().fold(arousal.len(), |d, f| d.min(f.len()));
        let features = features.map(|f| &f[..dim]);
        let mut sum = [[-0.0f64; 2]; N];
        for k in 0..dim {
            let (a, v) = (arousal[k], valence[k]);
            for (s, f) in sum.iter_mut().zip(&features) {
                let x = f[k].to_f64();
                s[0] += a * x;
                s[1] += v * x;
            }
        }
        sum.map(|s| [self.bias[0] + s[0], self.bias[1] + s[1]])
    }

    /// Gives every neuron of `network` the arousal-valence of its weight as
    /// its label (the Perception-GWR's labels).
    pub fn label<F: affcore_gwr::Real>(&self, network: &mut affcore_gwr::Network<F>) {
        network.set_label_dim(2);
        network.relabel(|w, label| {
            let av = self.apply(w);
            label[0] = F::from_f64(av[0]);
            label[1] = F::from_f64(av[1]);
        });
    }

    /// The concordance correlation coefficient (arousal, valence) of the
    /// readout's predictions for `features` (row-major) against `labels`.
    pub fn concordance(
        &self,
        features: &[f64],
        labels: &[[f64; 2]],
    ) -> Result<[f64; 2], crate::stats::StatsError> {
        let predicted: Vec<[f64; 2]> = features
            .chunks_exact(self.dim())
            .map(|f| self.apply(f))
            .collect();
        let column = |v: &[[f64; 2]], c: usize| v.iter().map(|p| p[c]).collect::<Vec<f64>>();
        Ok([
            crate::stats::ccc(&column(&predicted, 0), &column(labels, 0))?,
            crate::stats::ccc(&column(&predicted, 1), &column(labels, 1))?,
        ])
    }

    /// Least squares (with ridge penalty `ridge` on the weights, not the
    /// bias) of `labels` on `features` (row-major, `dim` values a row),
    /// solved through the Cholesky factor of the normal equations.
    pub fn fit(
        features: &[f64],
        dim: usize,
        labels: &[[f64; 2]],
        ridge: f64,
    ) -> Result<Readout, ReadoutError> {
        let n = labels.len();
        if n == 0 || dim == 0 || features.len() != n * dim {
            return Err(ReadoutError::Mismatch {
                features: features.len() / dim.max(1),
                labels: n,
            });
        }
        // Augmented design [f, 1]: normal matrix A (p x p) and right sides B (p x 2).
        let p = dim + 1;
        let mut a = vec![0.0; p * p];
        let mut b = vec![0.0; p * 2];
        for (row, y) in features.chunks_exact(dim).zip(labels) {
            for i in 0..p {
                let xi = if i < dim { row[i] } else { 1.0 };
                for j in 0..=i {
                    let xj = if j < dim { row[j] } else { 1.0 };
                    a[i * p + j] += xi * xj;
                }
                b[i * 2] += xi * y[0];
                b[i * 2 + 1] += xi * y[1];
            }
        }
        for i in 0..dim {
            a[i * p + i] += ridge;
        }
        // Cholesky A = L L^T in the lower triangle.
        for j in 0..p {
            let mut d = a[j * p + j];
            for k in 0..j {
                d -= a[j * p + k] * a[j * p + k];
            }
            if d <= 0.0 || !d.is_finite() {
                return Err(ReadoutError::Singular);
            }
            let d = d.sqrt();
            a[j * p + j] = d;
            for i in j + 1..p {
                let mut s = a[i * p + j];
                for k in 0..j {
                    s -= a[i * p + k] * a[j * p + k];
                }
                a[i * p + j] = s / d;
            }
        }
        // Solve L y = b, then L^T x = y, for both columns.
        let mut x = b;
        for c in 0..2 {
            for i in 0..p {
                let mut s = x[i * 2 + c];
                for k in 0..i {
                    s -= a[i * p + k] * x[k * 2 + c];
                }
                x[i * 2 + c] = s / a[i * p + i];
            }
            for i in (0..p).rev() {
                let mut s = x[i * 2 + c];
                for k in i + 1..p {
                    s -= a[k * p + i] * x[k * 2 + c];
                }
                x[i * 2 + c] = s / a[i * p + i];
            }
        }
        let mut weights = vec![0.0; 2 * dim];
        for i in 0..dim {
            weights[i] = x[i * 2];
            weights[dim + i] = x[i * 2 + 1];
        }
        Ok(Readout {
            weights,
            bias: [x[dim * 2], x[dim * 2 + 1]],
        })
    }
}

/// Labelled features: `n` expressions of arousal-valence drawn uniformly from
/// [-1, 1]^2, by the people `first..first + persons` in turn, with the noise
/// stream of `seed`. Returns row-major features and their labels.
pub fn labelled_features(
    space: &FeatureSpace,
    first: u64,
    persons: u64,
    n: usize,
    seed: u64,
) -> (Vec<f64>, Vec<[f64; 2]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Sample i is person i mod `persons`: only the first `n` people are
    // ever drawn, so no more are made (a billion people would not fit).
    let people: Vec<Person> = (first..first.saturating_add(persons.clamp(1, n.max(1) as u64)))
        .map(Person::sample)
        .collect();
    let mut features = vec![0.0; n * FEATURE_DIM];
    let mut labels = Vec::with_capacity(n);
    for (i, out) in features.chunks_exact_mut(FEATURE_DIM).enumerate() {
        let av = [2.0 * unit(&mut rng) - 1.0, 2.0 * unit(&mut rng) - 1.0];
        space.render(av, &people[i % people.len()], &mut rng, out);
        labels.push(av);
    }
    (features, labels)
}

/// What a perception source delivered for one 500 ms chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Chunk {
    /// A fused feature was written.
    Feature,
    /// The chunk passed without a usable feature (a modality was missing:
    /// no face found, silence); the pipeline skips what depends on it.
    Missing,
    /// The source has nothing more to show.
    Ended,
}

/// A source of fused 200-d features, one per 500 ms chunk of one user. The
/// synthetic stimulus source is one; a media source (face frames and voice
/// through the MCCNN) is another.
pub trait PerceptionSource: Send + Sync {
    /// Writes the next chunk's feature into `out` ([`FEATURE_DIM`] values)
    /// and says whether it did.
    fn next_chunk(&mut self, out: &mut [f64]) -> Chunk;
    /// Chunks still queued (a source that cannot tell returns 0 once ended).
    fn pending(&self) -> usize;
    /// Queues what the person shows next, one true (arousal, valence) per
    /// chunk, if this source renders affect (a simulated person); a source
    /// of recorded media returns false and ignores it.
    fn express(&mut self, trajectory: &[[f64; 2]]) -> bool {
        let _ = trajectory;
        false
    }
}

/// Synthetic stimuli: one person expressing queued arousal-valence
/// trajectories, rendered through the feature space with that person's
/// offset, expressiveness and noise. Each chunk is missing with probability
/// `missing` (drawn from the source's own stream, like the noise), so runs
/// with the same seed see the same chunks.
#[derive(Clone, Debug)]
pub struct SyntheticSource {
    space: std::sync::Arc<FeatureSpace>,
    person: Person,
    rng: ChaCha8Rng,
    queue: std::collections::VecDeque<[f64; 2]>,
    missing: f64,
}

impl SyntheticSource {
    /// Person `person` of the population, noise and gaps from `seed`.
    pub fn new(space: std::sync::Arc<FeatureSpace>, person: u64, seed: u64, missing: f64) -> Self {
        SyntheticSource {
            space,
            person: Person::sample(person),
            rng: ChaCha8Rng::seed_from_u64(seed),
            queue: std::collections::VecDeque::new(),
            missing: missing.clamp(0.0, 1.0),
        }
    }

    /// Queues a trajectory of true (arousal, valence), one per chunk.
    pub fn express(&mut self, trajectory: &[[f64; 2]]) {
        self.queue.extend(trajectory.iter().copied());
    }
}

impl PerceptionSource for SyntheticSource {
    fn next_chunk(&mut self, out: &mut [f64]) -> Chunk {
        let Some(av) = self.queue.pop_front() else {
            return Chunk::Ended;
        };
        // No draw when nothing can be missing, so that a gap-free source
        // renders exactly the stream it would without this option.
        if self.missing > 0.0 && unit(&mut self.rng) < self.missing {
            return Chunk::Missing;
        }
        self.space.render(av, &self.person, &mut self.rng, out);
        Chunk::Feature
    }

    fn pending(&self) -> usize {
        self.queue.len()
    }

    fn express(&mut self, trajectory: &[[f64; 2]]) -> bool {
        SyntheticSource::express(self, trajectory);
        true
    }
}

/// The Perception-GWR with its labels and the readout that made them: what
/// turns a fused feature into prototypes and their arousal-valence.
#[derive(Clone, Debug)]
pub struct PerceptionModel<F: affcore_gwr::Real> {
    /// The Perception-GWR; each neuron's label is the readout of its weight.
    pub network: affcore_gwr::Network<F>,
    /// The MCCNN's 2-unit output layer.
    pub readout: Readout,
}

/// What the Perception-GWR made of one chunk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Percept<F> {
    /// The winner neurons' weights, back to back (the affective memory's input).
    pub prototypes: Vec<F>,
    /// The winners' (arousal, valence) labels, nearest first.
    pub affect: Vec<[f64; 2]>,
}

impl<F> Percept<F> {
    /// No winners.
    pub fn clear(&mut self) {
        self.prototypes.clear();
        self.affect.clear();
    }
}

impl<F: affcore_gwr::Real> Percept<F> {
    /// Mean (arousal, valence) of the winners, if there are any.
    pub fn mean_affect(&self) -> Option<[f64; 2]> {
        mean_affect(&self.affect)
    }
}

/// Mean of a list of (arousal, valence) pairs; `None` when empty.
pub fn mean_affect(values: &[[f64; 2]]) -> Option<[f64; 2]> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let sum = values
        .iter()
        .fold([0.0, 0.0], |s, v| [s[0] + v[0], s[1] + v[1]]);
    Some([sum[0] / n, sum[1] / n])
}

impl<F: affcore_gwr::Real> PerceptionModel<F> {
    /// The `winners` prototypes nearest to `feature` and their affect,
    /// written into `percept` (cleared first).
    pub fn perceive(&self, feature: &[F], winners: usize, percept: &mut Percept<F>) {
        percept.clear();
        for n in self.network.nearest(feature, winners) {
            self.push_winner(n.index, percept);
        }
    }

    /// Neuron `i`'s weight and label appended to `percept`.
    pub fn push_winner(&self, i: u32, percept: &mut Percept<F>) {
        percept.prototypes.extend_from_slice(self.network.weight(i));
        let label = self.network.label(i);
        percept.affect.push([label[0].to_f64(), label[1].to_f64()]);
    }
}

/// The per-chunk search of a Perception-GWR (`f32`, one or two winners, at
/// least two neurons) for many users at once: its neurons prepared once
/// for the batched search ([`affcore_gwr::search::batch`]), which finds the
/// same winners as the network's own search but where two neurons lie
/// within the rounding of its dot-product form of each other, and whose
/// winners for a query do not depend on the other queries of the batch,
/// nor on the kernel (AVX-512, AVX2 or portable) or the thread count. A
/// session's perception is thus the same whichever sessions share its
/// World. Networks it cannot take (`f64`, more winners) are searched one
/// query at a time ([`PerceptionModel::perceive`]).
#[derive(Clone, Debug)]
pub struct WinnerIndex {
    index: Option<affcore_gwr::search::batch::BatchIndex>,
    winners: usize,
}

impl WinnerIndex {
    /// The index of `model`'s Perception-GWR for `winners` a chunk.
    pub fn new<F: affcore_gwr::Real>(model: &PerceptionModel<F>, winners: usize) -> WinnerIndex {
        let any: &dyn std::any::Any = &model.network;
        let index = any
            .downcast_ref::<affcore_gwr::Network<f32>>()
            .filter(|n| n.rows() == 1 && (1..=2).contains(&winners) && n.len() >= 2)
            .and_then(|n| {
                affcore_gwr::search::batch::BatchIndex::new(
                    n.weights(),
                    n.dim(),
                    &[1.0],
                    affcore_gwr::Distance::SquaredRows,
                )
                .ok()
            });
        WinnerIndex { index, winners }
    }

    /// The prepared neurons, where queries are searched in batches (their
    /// values as they are: a batched index is an `f32` network's).
    pub fn batch(&self) -> Option<&affcore_gwr::search::batch::BatchIndex> {
        self.index.as_ref()
    }

    /// `model`'s percept of one query: the batched search on one query
    /// where the index is batched (the winners a batch would give it), the
    /// network's own search otherwise.
    pub fn perceive<F: affcore_gwr::Real>(
        &self,
        model: &PerceptionModel<F>,
        query: &[F],
        percept: &mut Percept<F>,
    ) {
        match &self.index {
            Some(index) if query.len() == FEATURE_DIM && index.query_len() == FEATURE_DIM => {
                let q: [f32; FEATURE_DIM] = std::array::from_fn(|k| query[k].to_f64() as f32);
                let mut found = [affcore_gwr::Winners::default()];
                match index.search_into(&q, &mut found) {
                    Ok(()) => self.fill(model, &found[0], percept),
                    Err(_) => percept.clear(),
                }
            }
            _ => model.perceive(query, self.winners, percept),
        }
    }

    /// `percept` from one query's winners.
    pub fn fill<F: affcore_gwr::Real>(
        &self,
        model: &PerceptionModel<F>,
        found: &affcore_gwr::Winners<f32>,
        percept: &mut Percept<F>,
    ) {
        percept.clear();
        for &i in [found.b, found.s].iter().take(self.winners) {
            model.push_winner(i, percept);
        }
    }
}

/// Perceives a clip as the paper's pipeline does: each chunk's expression is
/// rendered into a feature, and the `winners` Perception-GWR neurons nearest
/// to it give their arousal-valence labels. Returns the labels, chunk after
/// chunk (`winners` per chunk). The network must carry 2-d labels.
pub fn perceive_clip<F: affcore_gwr::Real>(
    space: &std::sync::Arc<FeatureSpace>,
    clip: &crate::clips::Clip,
    perception: &affcore_gwr::Network<F>,
    winners: usize,
    seed: u64,
) -> Vec<[f64; 2]> {
    let mut source = SyntheticSource::new(
        space.clone(),
        clip.person,
        derive_seed(seed, "perceive"),
        0.0,
    );
    source.express(&clip.chunks);
    perceive_source(&mut source, perception, winners)
}

/// The arousal-valence labels of the `winners` Perception-GWR neurons
/// nearest to each feature `source` delivers, until it ends (chunks without
/// a feature give none).
pub fn perceive_source<F: affcore_gwr::Real>(
    source: &mut dyn PerceptionSource,
    perception: &affcore_gwr::Network<F>,
    winners: usize,
) -> Vec<[f64; 2]> {
    let mut feature = vec![0.0; FEATURE_DIM];
    let mut query = vec![F::ZERO; FEATURE_DIM];
    let mut out = Vec::with_capacity(source.pending() * winners);
    loop {
        match source.next_chunk(&mut feature) {
            Chunk::Ended => break,
            Chunk::Missing => continue,
            Chunk::Feature => {}
        }
        for (q, f) in query.iter_mut().zip(&feature) {
            *q = F::from_f64(*f);
        }
        for n in perception.nearest(&query, winners) {
            out.push([n.label[0].to_f64(), n.label[1].to_f64()]);
        }
    }
    out
}

/// Recorded media: the fused features the MCCNN extracted from a clip's
/// chunks, played back in order. Each chunk is missing with probability
/// `missing` (drawn from the source's own stream), as with the synthetic
/// source.
#[derive(Clone, Debug)]
pub struct RecordedSource {
    features: std::sync::Arc<Vec<Vec<f64>>>,
    next: usize,
    rng: ChaCha8Rng,
    missing: f64,
}

impl RecordedSource {
    /// Plays `features` (one 200-d row per chunk), gaps drawn from `seed`.
    pub fn new(features: std::sync::Arc<Vec<Vec<f64>>>, seed: u64, missing: f64) -> Self {
        RecordedSource {
            features,
            next: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            missing: missing.clamp(0.0, 1.0),
        }
    }
}

impl PerceptionSource for RecordedSource {
    fn next_chunk(&mut self, out: &mut [f64]) -> Chunk {
        let Some(f) = self.features.get(self.next) else {
            return Chunk::Ended;
        };
        self.next += 1;
        if self.missing > 0.0 && unit(&mut self.rng) < self.missing {
            return Chunk::Missing;
        }
        out.copy_from_slice(f);
        Chunk::Feature
    }

    fn pending(&self) -> usize {
        self.features.len() - self.next
    }
}

#[cfg(test)]
mod tests {
    //! The synthetic perception source and the readout.

    use crate::perception::{
        ACTIVATION_SCALE, Expression, FEATURE_DIM, FeatureSpace, Person, Readout,
        labelled_features, unit,
    };
    use crate::stats::ccc;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::SeedableRng;

    #[test]
    fn least_squares_recovers_a_linear_readout_exactly() {
        let dim = 6;
        let truth = Readout {
            weights: (0..2 * dim).map(|i| (i as f64 * 0.37).sin()).collect(),
            bias: [0.25, -0.5],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let features: Vec<f64> = (0..200 * dim).map(|_| unit(&mut rng) - 0.5).collect();
        let labels: Vec<[f64; 2]> = features.chunks_exact(dim).map(|f| truth.apply(f)).collect();
        let fitted = Readout::fit(&features, dim, &labels, 0.0).expect("fits");
        for (a, b) in fitted.weights.iter().zip(&truth.weights) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        assert!((fitted.bias[0] - 0.25).abs() < 1e-9 && (fitted.bias[1] + 0.5).abs() < 1e-9);
        assert!(Readout::fit(&features, dim, &labels[1..], 0.0).is_err());
    }

    #[test]
    fn the_feature_space_is_seeded_bounded_and_personal() {
        let space = FeatureSpace::new(9);
        assert_eq!(space, FeatureSpace::new(9));
        assert_ne!(space, FeatureSpace::new(10));
        let (alice, bob) = (Person::sample(1), Person::sample(2));
        let render = |person: &Person, av| {
            let mut out = vec![0.0; FEATURE_DIM];
            space.render(av, person, &mut ChaCha8Rng::seed_from_u64(5), &mut out);
            out
        };
        let a = render(&alice, [0.5, -0.2]);
        assert_eq!(
            a,
            render(&alice, [0.5, -0.2]),
            "same person, affect and noise stream"
        );
        assert!(a.iter().all(|v| v.abs() < 1.5 * ACTIVATION_SCALE));
        let distance = |x: &[f64], y: &[f64]| {
            x.iter()
                .zip(y)
                .map(|(p, q)| (p - q) * (p - q))
                .sum::<f64>()
                .sqrt()
        };
        let other_person = distance(&a, &render(&bob, [0.5, -0.2]));
        let other_affect = distance(&a, &render(&alice, [-0.5, 0.6]));
        assert!(
            other_person > 0.5 && other_affect > 0.5,
            "{other_person} {other_affect}"
        );
    }

    #[test]
    fn the_vectorised_render_keeps_the_mixing_sums_and_changes_tanh_by_a_rounding() {
        let space = FeatureSpace::new(2020);
        let person = Person::sample(3);
        let mut draws = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200 {
            let av = [2.0 * unit(&mut draws) - 1.0, 2.0 * unit(&mut draws) - 1.0];
            let z = [person.expressiveness * av[0], person.expressiveness * av[1]];
            // Without noise, the baseline build, the AVX2 build and libm's
            // tanh over FeatureSpace::mix's sums.
            let quiet = Person {
                noise: 0.0,
                ..person.clone()
            };
            let e = Expression {
                z,
                basis: space.basis(z),
                person: &quiet,
                noise: [0.0; FEATURE_DIM],
            };
            let mut baseline = [0.0; FEATURE_DIM];
            space.activate(&e, &mut baseline);
            #[cfg(target_arch = "x86_64")]
            if crate::fastmath::avx2() {
                let mut wide = [0.0; FEATURE_DIM];
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe { space.activate_avx2(&e, &mut wide) };
                assert_eq!(baseline.map(f64::to_bits), wide.map(f64::to_bits));
            }
            let mixed = space.mix(&e.basis);
            for k in 0..FEATURE_DIM {
                let lin = space.linear[k][0] * z[0] + space.linear[k][1] * z[1];
                let exact = ACTIVATION_SCALE * (mixed[k] + lin + person.offset[k]).tanh();
                let ulps = exact.to_bits().abs_diff(baseline[k].to_bits());
                assert!(
                    ulps <= 4,
                    "feature {k}: {exact} vs {} ({ulps} ulps)",
                    baseline[k]
                );
            }
        }
    }

    #[test]
    fn a_fitted_readout_generalises_to_new_people() {
        let space = FeatureSpace::new(2020);
        let (train_x, train_y) = labelled_features(&space, 0, 24, 6000, 1);
        let (test_x, test_y) = labelled_features(&space, 100, 8, 2000, 2);
        let readout = Readout::fit(&train_x, FEATURE_DIM, &train_y, 1e-3).expect("fits");
        let [arousal, valence] = readout.concordance(&test_x, &test_y).expect("ccc");
        eprintln!("held-out CCC: arousal {arousal:.3}, valence {valence:.3}");
        assert!(
            arousal > 0.8 && valence > 0.8,
            "arousal {arousal}, valence {valence}"
        );
        assert!(
            arousal < 0.999 && valence < 0.999,
            "the space must not be linear"
        );
    }

    #[test]
    fn ccc_matches_its_definition() {
        // numpy: x, y below; 2*cov/(var_x+var_y+(mx-my)^2) with population moments.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.2, 1.9, 3.3, 3.7, 5.4];
        let want = 0.9812409812409811;
        assert!((ccc(&x, &y).expect("ccc") - want).abs() < 1e-12);
        assert_eq!(ccc(&x, &x), Ok(1.0));
        let negated: Vec<f64> = x.iter().map(|v| -v + 6.0).collect();
        assert!((ccc(&x, &negated).expect("ccc") + 1.0).abs() < 1e-12);
        let shifted: Vec<f64> = x.iter().map(|v| v + 1.0).collect();
        // var 2 each, squared bias 1: 2 * 2 / (2 + 2 + 1); correlation alone would say 1.
        assert!(
            (ccc(&x, &shifted).expect("ccc") - 0.8).abs() < 1e-12,
            "bias is penalised"
        );
        assert!(ccc(&x, &y[..4]).is_err());
    }

    #[test]
    fn clips_follow_their_arousal_band_and_envelope() {
        use crate::clips::{ArousalBand, generate_clips};
        for (band, lo, hi) in [
            (ArousalBand::High, 0.4, 1.0),
            (ArousalBand::Low, -1.0, -0.2),
            (ArousalBand::Any, -1.0, 1.0),
        ] {
            let clips = generate_clips(30, band, 16, 7, 3);
            assert_eq!(clips, generate_clips(30, band, 16, 7, 3), "seeded");
            assert_eq!(clips.len(), 30);
            assert_eq!(clips[4].person, 11);
            for clip in &clips {
                assert!(
                    (lo..=hi).contains(&clip.target[0]),
                    "{band:?} {:?}",
                    clip.target
                );
                assert_eq!(clip.chunks.len(), 16);
                assert!(clip.chunks.iter().flatten().all(|v| v.abs() <= 1.0));
                // Onset near neutral, apex near the target.
                let (first, apex) = (clip.chunks[0], clip.chunks[8]);
                assert!(first[0].abs() < 0.3, "{first:?}");
                assert!(
                    (apex[0] - clip.target[0]).abs() < 0.25,
                    "{apex:?} vs {:?}",
                    clip.target
                );
            }
        }
    }

    #[test]
    fn perceiving_a_clip_reads_the_winners_labels() {
        use crate::clips::{ArousalBand, generate_clips};
        use crate::perception::perceive_clip;
        use affcore_gwr::{GwrParams, Network};
        // A two-neuron map labelled (+0.5, 0) and (-0.5, 0).
        let space = std::sync::Arc::new(FeatureSpace::new(1));
        let (features, _) = labelled_features(&space, 0, 2, 2, 9);
        let mut net = Network::<f64>::from_seeds(
            GwrParams::reference(),
            2,
            &features[..FEATURE_DIM],
            &features[FEATURE_DIM..],
        )
        .expect("seeds");
        net.set_label(0, &[0.5, 0.0]);
        net.set_label(1, &[-0.5, 0.0]);
        let clip = &generate_clips(1, ArousalBand::High, 5, 0, 4)[0];
        let perceived = perceive_clip(&space, clip, &net, 2, 8);
        assert_eq!(perceived.len(), 10, "two winners for each of five chunks");
        for pair in perceived.chunks_exact(2) {
            assert_ne!(pair[0], pair[1], "the two winners are different neurons");
            assert!(pair.iter().all(|l| *l == [0.5, 0.0] || *l == [-0.5, 0.0]));
        }
        assert_eq!(perceived, perceive_clip(&space, clip, &net, 2, 8), "seeded");
    }

    #[test]
    fn more_people_than_samples_makes_only_the_people_drawn() {
        let space = FeatureSpace::new(5);
        // A billion (or 2^64 - 1) people for 40 samples: only the first 40
        // are made, and the features are those of the people drawn.
        let few = labelled_features(&space, 0, 40, 40, 9);
        assert_eq!(labelled_features(&space, 0, 1_000_000_000, 40, 9), few);
        assert_eq!(labelled_features(&space, 0, u64::MAX, 40, 9), few);
        // Fewer people than samples: each is drawn in turn, as before.
        let (values, labels) = labelled_features(&space, 0, 3, 40, 9);
        assert_eq!((values.len(), labels.len()), (40 * FEATURE_DIM, 40));
    }
}
