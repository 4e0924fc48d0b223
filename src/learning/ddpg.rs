//! DDPG (Lillicrap et al., 2015) with the paper's networks, on burn's Flex
//! CPU backend.
//!
//! - **Actor:** the state 4-tuple (mood arousal, mood valence, the rejected
//!   offer's robot and participant shares) -> FC 50 (ReLU) -> 1 output
//!   (tanh), the update to the participant's share in units of the action
//!   range.
//! - **Critic:** state -> FC 50 and action -> FC 50 (ReLU each),
//!   concatenated -> FC 10 (ReLU) -> Q.
//!
//! Target copies of both follow by soft updates (tau); transitions go to a
//! replay buffer sampled uniformly; exploration adds Gaussian noise whose
//! standard deviation falls linearly over the episodes. All randomness
//! (initial weights, replay sampling, noise) comes from the config's seed,
//! and the Flex backend runs single-threaded here, so a seed gives the same
//! policy bit for bit. The state needs no normalisation: mood components
//! lie in [-1, 1] and shares in [0, 1].

use burn::module::Param;
use burn::nn::{Linear, Relu};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use burn::tensor::TensorData;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use affcore_components::negotiation::{PlainActor, Transition};
use affcore_components::perception::{normal, unit};

/// DDPG's hyper-parameters (the paper gives none of them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct DdpgConfig {
    /// Discount gamma.
    #[serde(default = "gamma")]
    pub gamma: f32,
    /// Soft-update rate tau of the target networks.
    #[serde(default = "tau")]
    pub tau: f32,
    /// Adam learning rate of the actor.
    #[serde(default = "actor_lr")]
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    #[serde(default = "critic_lr")]
    pub critic_lr: f64,
    /// Minibatch size.
    #[serde(default = "batch")]
    pub batch: usize,
    /// Replay buffer capacity (oldest transitions are dropped).
    #[serde(default = "replay")]
    pub replay: usize,
    /// Transitions collected before learning starts.
    #[serde(default = "warmup")]
    pub warmup: usize,
    /// Exploration noise standard deviation at the first episode.
    #[serde(default = "noise_start")]
    pub noise_start: f64,
    /// ... and at the last.
    #[serde(default = "noise_end")]
    pub noise_end: f64,
    /// How the output layers start.
    #[serde(default)]
    pub init: OutputInit,
    /// Seed of the initial weights, the replay sampling and the noise.
    #[serde(default)]
    pub seed: u64,
}

/// How the output layers of the actor and the critic are initialised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputInit {
    /// Lillicrap et al.'s: U(-3e-3, 3e-3), "to ensure the initial outputs
    /// for the policy and value estimates were near zero". The untrained
    /// policy barely moves its offer, so learning starts from negotiations
    /// that run long and often abort, as the paper's learning curve does.
    #[default]
    Lillicrap,
    /// U(-k, k) with k = 1 / sqrt(fan-in), as the hidden layers: the
    /// untrained policy already raises or cuts its offer by a large step
    /// every round, whichever its draw gives.
    FanIn,
}

fn gamma() -> f32 {
    // A negotiation lasts about 10 offers; 0.9 values a point now over a
    // point ten offers later about 3 to 1, so lingering on low offers that
    // are rarely accepted does not pay.
    0.9
}
fn tau() -> f32 {
    0.01
}
fn actor_lr() -> f64 {
    1e-4
}
fn critic_lr() -> f64 {
    1e-3
}
fn batch() -> usize {
    64
}
fn replay() -> usize {
    50_000
}
fn warmup() -> usize {
    500
}
fn noise_start() -> f64 {
    0.5
}
fn noise_end() -> f64 {
    0.05
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            gamma: gamma(),
            tau: tau(),
            actor_lr: actor_lr(),
            critic_lr: critic_lr(),
            batch: batch(),
            replay: replay(),
            warmup: warmup(),
            noise_start: noise_start(),
            noise_end: noise_end(),
            init: OutputInit::Lillicrap,
            seed: 0,
        }
    }
}

/// State dimension.
pub const STATE: usize = 4;
/// Hidden units of the actor and of each critic branch (the paper's 50).
pub const HIDDEN: usize = 50;
/// Units of the critic's joint layer (the paper's 10).
pub const JOINT: usize = 10;

/// The actor network.
#[derive(Module, Debug)]
pub struct Actor {
    /// FC 50.
    pub hidden: Linear,
    /// FC 1.
    pub output: Linear,
    relu: Relu,
}

/// A fully connected layer with weights and biases drawn from U(-k, k),
/// k = 1 / sqrt(inputs) (the usual initialisation, and burn's), from `rng`:
/// the weights depend on the seed alone, not on a backend's global
/// generator that other threads may draw from.
pub fn linear(inputs: usize, outputs: usize, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
    linear_within(inputs, outputs, 1.0 / (inputs as f64).sqrt(), rng, device)
}

/// A fully connected layer with weights and biases drawn from U(-k, k).
pub fn linear_within(
    inputs: usize,
    outputs: usize,
    k: f64,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Linear {
    let mut draw = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| (k * (2.0 * unit(rng) - 1.0)) as f32)
            .collect()
    };
    let weight = draw(inputs * outputs);
    let bias = draw(outputs);
    linear_from(weight, bias, [inputs, outputs], device)
}

/// A fully connected layer with the given weights (`inputs` x `outputs`,
/// row-major) and biases.
pub fn linear_from(
    weight: Vec<f32>,
    bias: Vec<f32>,
    [inputs, outputs]: [usize; 2],
    device: &Device,
) -> Linear {
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(weight, [inputs, outputs]),
            device,
        )),
        bias: Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(bias, [outputs]),
            device,
        ))),
    }
}

impl OutputInit {
    /// The output layer of `inputs` inputs and one output.
    fn output(self, inputs: usize, rng: &mut ChaCha8Rng, device: &Device) -> Linear {
        match self {
            OutputInit::Lillicrap => linear_within(inputs, 1, 3e-3, rng, device),
            OutputInit::FanIn => linear(inputs, 1, rng, device),
        }
    }
}

impl Actor {
    /// A freshly initialised actor.
    pub fn new(init: OutputInit, rng: &mut ChaCha8Rng, device: &Device) -> Actor {
        Actor {
            hidden: linear(STATE, HIDDEN, rng, device),
            output: init.output(HIDDEN, rng, device),
            relu: Relu::new(),
        }
    }

    /// An actor with given layers.
    pub fn from_layers(hidden: Linear, output: Linear) -> Actor {
        Actor {
            hidden,
            output,
            relu: Relu::new(),
        }
    }

    /// Actions in [-1, 1] for a batch of states `[n, 4]`.
    pub fn forward(&self, state: Tensor<2>) -> Tensor<2> {
        self.output
            .forward(self.relu.forward(self.hidden.forward(state)))
            .tanh()
    }
}

/// The critic network.
#[derive(Module, Debug)]
pub struct Critic {
    state: Linear,
    action: Linear,
    joint: Linear,
    q: Linear,
    relu: Relu,
}

impl Critic {
    /// A freshly initialised critic.
    pub fn new(init: OutputInit, rng: &mut ChaCha8Rng, device: &Device) -> Critic {
        Critic {
            state: linear(STATE, HIDDEN, rng, device),
            action: linear(1, HIDDEN, rng, device),
            joint: linear(2 * HIDDEN, JOINT, rng, device),
            q: init.output(JOINT, rng, device),
            relu: Relu::new(),
        }
    }

    /// Q for a batch of states `[n, 4]` and actions `[n, 1]`.
    pub fn forward(&self, state: Tensor<2>, action: Tensor<2>) -> Tensor<2> {
        let s = self.relu.forward(self.state.forward(state));
        let a = self.relu.forward(self.action.forward(action));
        let joint = self
            .relu
            .forward(self.joint.forward(Tensor::cat(vec![s, a], 1)));
        self.q.forward(joint)
    }
}

/// `target <- (1 - tau) target + tau online`, layer by layer.
fn blend(target: Linear, online: &Linear, tau: f32) -> Linear {
    let w = online.weight.val();
    let weight = target
        .weight
        .map(|t| (t.mul_scalar(1.0 - tau) + w.mul_scalar(tau)).detach());
    let bias = match (target.bias, &online.bias) {
        (Some(tb), Some(ob)) => {
            let b = ob.val();
            Some(tb.map(|t| (t.mul_scalar(1.0 - tau) + b.mul_scalar(tau)).detach()))
        }
        (bias, _) => bias,
    };
    Linear { weight, bias }
}

impl Actor {
    fn soft_update(self, online: &Actor, tau: f32) -> Actor {
        Actor {
            hidden: blend(self.hidden, &online.hidden, tau),
            output: blend(self.output, &online.output, tau),
            relu: self.relu,
        }
    }
}

impl Critic {
    fn soft_update(self, online: &Critic, tau: f32) -> Critic {
        Critic {
            state: blend(self.state, &online.state, tau),
            action: blend(self.action, &online.action, tau),
            joint: blend(self.joint, &online.joint, tau),
            q: blend(self.q, &online.q, tau),
            relu: self.relu,
        }
    }
}

/// A fixed-capacity ring of transitions.
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    items: Vec<Transition>,
    capacity: usize,
    next: usize,
}

impl ReplayBuffer {
    /// An empty buffer.
    pub fn new(capacity: usize) -> ReplayBuffer {
        ReplayBuffer {
            items: Vec::with_capacity(capacity.min(1 << 16)),
            capacity: capacity.max(1),
            next: 0,
        }
    }

    /// Adds a transition, dropping the oldest when full.
    pub fn push(&mut self, t: Transition) {
        if self.items.len() < self.capacity {
            self.items.push(t);
        } else {
            self.items[self.next] = t;
        }
        self.next = (self.next + 1) % self.capacity;
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// `n` transitions drawn uniformly with replacement.
    pub fn sample(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<Transition> {
        (0..n)
            .map(|_| self.items[(rng.next_u64() % self.items.len() as u64) as usize])
            .collect()
    }
}

/// The learner: actor, critic, their targets and optimisers, the replay
/// buffer and the noise stream.
pub struct Ddpg {
    /// The configuration.
    pub config: DdpgConfig,
    device: Device,
    /// The actor (the policy).
    pub actor: Actor,
    critic: Critic,
    actor_target: Actor,
    critic_target: Critic,
    actor_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    /// The replay buffer.
    pub replay: ReplayBuffer,
    rng: ChaCha8Rng,
    /// Learning updates done.
    pub updates: usize,
}

/// The device the learner runs on: Flex with autodiff.
pub fn learning_device() -> Device {
    Device::flex().autodiff()
}

fn batch_tensor(rows: &[[f32; STATE]], device: &Device) -> Tensor<2> {
    let values: Vec<f32> = rows.iter().flatten().copied().collect();
    Tensor::from_data(TensorData::new(values, [rows.len(), STATE]), device)
}

fn column(values: Vec<f32>, device: &Device) -> Tensor<2> {
    let n = values.len();
    Tensor::from_data(TensorData::new(values, [n, 1]), device)
}

impl Ddpg {
    /// A new learner with weights drawn from the config's seed.
    pub fn new(config: DdpgConfig) -> Ddpg {
        let device = learning_device();
        let mut init =
            ChaCha8Rng::seed_from_u64(affcore_components::synth::derive_seed(config.seed, "init"));
        let actor = Actor::new(config.init, &mut init, &device);
        let critic = Critic::new(config.init, &mut init, &device);
        Ddpg {
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor,
            critic,
            actor_optim: AdamConfig::new().init(),
            critic_optim: AdamConfig::new().init(),
            replay: ReplayBuffer::new(config.replay),
            rng: ChaCha8Rng::seed_from_u64(affcore_components::synth::derive_seed(
                config.seed,
                "ddpg",
            )),
            updates: 0,
            device,
            config,
        }
    }

    /// The actor's action for one state, without noise.
    pub fn act(&self, state: [f32; STATE]) -> f32 {
        act(&self.actor, state, &self.device)
    }

    /// The action with Gaussian exploration noise of standard deviation
    /// `sigma`, clipped to [-1, 1].
    pub fn explore(&mut self, state: [f32; STATE], sigma: f64) -> f32 {
        let a = f64::from(self.act(state)) + sigma * normal(&mut self.rng);
        a.clamp(-1.0, 1.0) as f32
    }

    /// A uniform random action (for the warm-up).
    pub fn random_action(&mut self) -> f32 {
        (2.0 * unit(&mut self.rng) - 1.0) as f32
    }

    /// Stores a transition and, once the buffer holds `warmup`
    /// transitions, learns from one minibatch. Returns the critic's loss
    /// when it learned.
    pub fn observe(&mut self, t: Transition) -> Option<f32> {
        self.replay.push(t);
        if self.replay.len() < self.config.warmup.max(self.config.batch) {
            return None;
        }
        Some(self.learn())
    }

    fn learn(&mut self) -> f32 {
        let c = self.config;
        let batch = self.replay.sample(c.batch, &mut self.rng);
        let d = &self.device;
        let states = batch_tensor(&batch.iter().map(|t| t.state).collect::<Vec<_>>(), d);
        let next = batch_tensor(&batch.iter().map(|t| t.next).collect::<Vec<_>>(), d);
        let actions = column(batch.iter().map(|t| t.action).collect(), d);
        let rewards = column(batch.iter().map(|t| t.reward).collect(), d);
        let alive = column(
            batch
                .iter()
                .map(|t| if t.done { 0.0 } else { 1.0 })
                .collect(),
            d,
        );
        // Critic: y = r + gamma (1 - done) Q'(s', mu'(s')).
        let next_q = self
            .critic_target
            .forward(next.clone(), self.actor_target.forward(next))
            .detach();
        let y = (rewards + alive * next_q.mul_scalar(c.gamma)).detach();
        let q = self.critic.forward(states.clone(), actions);
        let loss = (q - y).powf_scalar(2.0).mean();
        let loss_value = scalar(&loss);
        let grads = GradientsParams::from_grads(loss.backward(), &self.critic);
        self.critic = self
            .critic_optim
            .step(c.critic_lr, self.critic.clone(), grads);
        // Actor: ascend Q(s, mu(s)); only the actor's gradients are applied.
        let actor_loss = self
            .critic
            .forward(states.clone(), self.actor.forward(states))
            .mean()
            .neg();
        let grads = GradientsParams::from_grads(actor_loss.backward(), &self.actor);
        self.actor = self.actor_optim.step(c.actor_lr, self.actor.clone(), grads);
        self.actor_target = self.actor_target.clone().soft_update(&self.actor, c.tau);
        self.critic_target = self.critic_target.clone().soft_update(&self.critic, c.tau);
        self.updates += 1;
        loss_value
    }
}

fn scalar(t: &Tensor<1>) -> f32 {
    t.clone()
        .into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

impl Actor {
    /// The actor as plain arrays: the same function without the autodiff
    /// graph, for evaluating many states (every forward pass of a tracked
    /// actor leaves nodes in burn's autodiff graph that only a backward
    /// pass frees, and a learner trained after many such passes slows down
    /// by orders of magnitude).
    pub fn plain(&self, max_step: f64) -> PlainActor {
        let values = |t: Tensor<2>| t.into_data().try_to_vec::<f32>().unwrap_or_default();
        let bias = |l: &Linear| {
            l.bias
                .as_ref()
                .map(|b| b.val().into_data().try_to_vec::<f32>().unwrap_or_default())
                .unwrap_or_default()
        };
        let hidden = (values(self.hidden.weight.val()), bias(&self.hidden));
        let output = (values(self.output.weight.val()), bias(&self.output));
        // The shapes are the actor's own, so `new` cannot refuse them.
        PlainActor::new(hidden, output, max_step)
            .unwrap_or_else(|| unreachable!("the actor's layers have the plain actor's shapes"))
    }
}

/// The action of `actor` for one state.
pub fn act(actor: &Actor, state: [f32; STATE], device: &Device) -> f32 {
    let out = actor.forward(batch_tensor(&[state], device)).detach();
    out.into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(0.0)
}
