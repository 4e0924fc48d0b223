//! GWR and Gamma-GWR parameters, the options on which the sources disagree,
//! and the named presets.
//!
//! The paper (Churamani et al., eq. 1-6) prints the equations but leaves out
//! most of what decides how a map grows; the public reference code (GDM's
//! `gammagwr.py`) fills the gaps and disagrees with the paper in several
//! places. Every such point is an enum here, so that an experiment names the
//! variant it ran instead of inheriting one silently.

use serde::{Deserialize, Serialize};

/// How the distance d_i of neuron i to the global context G is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Distance {
    /// d_i = || sum_k alpha_k (W_{i,k} - G_k) ||: the Euclidean norm of the
    /// alpha-weighted sum of the difference vectors (reference code).
    WeightedSumNorm,
    /// d_i = sum_k alpha_k ||W_{i,k} - G_k||^2 (the paper's eq. 2). Squared
    /// distances make activations exp(-d) larger, so the same thresholds
    /// insert far fewer neurons.
    SquaredRows,
    /// d_i = sum_k alpha_k ||W_{i,k} - G_k||.
    SumOfNorms,
}

/// How the global context G_k (k >= 1) is formed from the previous BMU's rows P.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContextRule {
    /// G_k = beta P_k + (1 - beta) P_{k-1} (reference code).
    PreviousRows,
    /// G_k = beta P_0 + (1 - beta) P_{k-1} (the paper's eq. 3: beta w_b + ...).
    PaperEq3,
}

/// Which edges age on a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EdgeAging {
    /// Every existing edge ages by one every sample (reference code).
    EveryEdge,
    /// Only the BMU's edges age, and only on a step without insertion
    /// (Marsland et al. 2002).
    Marsland,
}

/// When edges older than the maximum age are removed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pruning {
    /// At the end of every epoch (reference code).
    EndOfEpoch,
    /// After every step.
    EveryStep,
}

/// When neurons left without an edge are removed. Removal never leaves fewer
/// than two neurons.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IsolatedRemoval {
    /// Once, at the end of training (reference code).
    EndOfTraining,
    /// After every step.
    EveryStep,
    /// Never.
    Never,
}

/// The order of the BMU's habituation and weight update on an update step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BmuOrder {
    /// Habituate, then adapt with the new h_b (reference code).
    HabituateThenAdapt,
    /// Adapt with the old h_b, then habituate.
    AdaptThenHabituate,
}

/// Every point on which the paper and the reference code disagree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct GwrOptions {
    /// Distance measure.
    pub distance: Distance,
    /// Global-context recursion.
    pub context_rule: ContextRule,
    /// Edge aging.
    pub aging: EdgeAging,
    /// Pruning of edges older than `max_age`.
    pub pruning: Pruning,
    /// Removal of isolated neurons.
    pub isolated: IsolatedRemoval,
    /// BMU habituation versus update order.
    pub bmu_order: BmuOrder,
}

/// A named set of options and default constants.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The GDM reference numerics.
    Reference,
    /// Reference numerics with Marsland aging, per-step pruning and per-step
    /// isolated removal keeping two neurons: the only reading under which the
    /// paper's maximum ages (50 and 5) keep a map alive.
    Paper,
}

impl Preset {
    /// The preset's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Reference => "reference",
            Preset::Paper => "paper",
        }
    }

    /// Parses a preset name.
    pub fn from_name(name: &str) -> Option<Preset> {
        match name {
            "reference" => Some(Preset::Reference),
            "paper" => Some(Preset::Paper),
            _ => None,
        }
    }

    /// The options of this preset.
    pub fn options(self) -> GwrOptions {
        let reference = GwrOptions {
            distance: Distance::WeightedSumNorm,
            context_rule: ContextRule::PreviousRows,
            aging: EdgeAging::EveryEdge,
            pruning: Pruning::EndOfEpoch,
            isolated: IsolatedRemoval::EndOfTraining,
            bmu_order: BmuOrder::HabituateThenAdapt,
        };
        match self {
            Preset::Reference => reference,
            Preset::Paper => GwrOptions {
                aging: EdgeAging::Marsland,
                pruning: Pruning::EveryStep,
                isolated: IsolatedRemoval::EveryStep,
                ..reference
            },
        }
    }

    /// The preset's full parameter set. `reference` carries the reference
    /// code's constants (its insertion threshold is a call argument there;
    /// 0.95 is the value of the golden cases); `paper` carries the paper's
    /// Perception-GWR row (h_T 0.2, a_T 0.5, max age 50, K 0).
    pub fn params(self) -> GwrParams {
        match self {
            Preset::Reference => GwrParams::reference(),
            Preset::Paper => PaperModel::PerceptionGwr.params(),
        }
    }
}

/// The five self-organising models of the paper's parameter table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PaperModel {
    /// Perception-GWR: h_T 0.2, a_T 0.5, max age 50, K 0.
    PerceptionGwr,
    /// Affective memory: h_T 0.5, a_T 0.8, max age 5, K 10.
    AffectiveMemory,
    /// Time-perception core: h_T 0.5, a_T 0.9, max age 5, K 5.
    TimePerception,
    /// Social-conditioning core: h_T 0.5, a_T 0.9, max age 5, K 5.
    SocialConditioning,
    /// Robot mood: h_T 0.5, a_T 0.9, max age 5, K 10.
    Mood,
}

impl PaperModel {
    /// The model's row of the paper's table on top of the `paper` options.
    pub fn params(self) -> GwrParams {
        let (h_t, a_t, max_age, contexts) = match self {
            PaperModel::PerceptionGwr => (0.2, 0.5, 50, 0),
            PaperModel::AffectiveMemory => (0.5, 0.8, 5, 10),
            PaperModel::TimePerception => (0.5, 0.9, 5, 5),
            PaperModel::SocialConditioning => (0.5, 0.9, 5, 5),
            PaperModel::Mood => (0.5, 0.9, 5, 10),
        };
        GwrParams {
            contexts,
            activation_threshold: a_t,
            habituation_threshold: h_t,
            max_age,
            options: Preset::Paper.options(),
            ..GwrParams::reference()
        }
    }
}

/// All parameters of one GWR or Gamma-GWR network.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct GwrParams {
    /// Number of context descriptors K (Gamma filter order); 0 is plain GWR.
    pub contexts: usize,
    /// Insertion (activation) threshold a_T: a new neuron is considered when
    /// the BMU's activation exp(-d_b) falls below it.
    pub activation_threshold: f64,
    /// Habituation threshold h_T: only a BMU that has fired enough (h_b below
    /// it) may trigger an insertion.
    pub habituation_threshold: f64,
    /// Habituation rate of the BMU, tau_b.
    pub tau_b: f64,
    /// Habituation rate of the BMU's neighbours, tau_n.
    pub tau_n: f64,
    /// Habituation curve constant kappa; h converges to 1 - 1/kappa.
    pub kappa: f64,
    /// Learning rate of the BMU, epsilon_b.
    pub eps_b: f64,
    /// Learning rate of the BMU's neighbours, epsilon_n.
    pub eps_n: f64,
    /// Context blending beta of the global-context recursion.
    pub beta: f64,
    /// Maximum edge age; edges strictly older are pruned.
    pub max_age: u32,
    /// Largest number of neurons; `None` is unlimited. A parameter of its own
    /// (the reference code ties it to the number of samples per call, which
    /// would stop an online memory fed one sample at a time from growing).
    pub max_nodes: Option<usize>,
    /// A new neuron's rows are `f W_b + (1 - f) G`; 0.5 in every source.
    pub new_node_factor: f64,
    /// The options on which the sources disagree.
    pub options: GwrOptions,
}

impl Default for GwrParams {
    fn default() -> Self {
        GwrParams::reference()
    }
}

/// A parameter value that the GWR cannot run with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("GWR parameter `{field}` = {value}: {reason}")]
#[non_exhaustive]
pub struct InvalidParam {
    /// The parameter's name as the CLI and scenarios spell it.
    pub field: &'static str,
    /// The offending value, as text.
    pub value: String,
    /// What a valid value is.
    pub reason: &'static str,
}

impl GwrParams {
    /// The reference code's constants, with the golden cases' a_T = 0.95.
    pub fn reference() -> GwrParams {
        GwrParams {
            contexts: 0,
            activation_threshold: 0.95,
            habituation_threshold: 0.1,
            tau_b: 0.3,
            tau_n: 0.1,
            kappa: 1.05,
            eps_b: 0.2,
            eps_n: 0.001,
            beta: 0.7,
            max_age: 600,
            max_nodes: None,
            new_node_factor: 0.5,
            options: Preset::Reference.options(),
        }
    }

    /// Checks every value; the error names the first bad one.
    pub fn validate(&self) -> Result<(), InvalidParam> {
        fn check(
            field: &'static str,
            value: f64,
            ok: bool,
            reason: &'static str,
        ) -> Result<(), InvalidParam> {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(InvalidParam {
                    field,
                    value: value.to_string(),
                    reason,
                })
            }
        }
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        check(
            "activation-threshold",
            self.activation_threshold,
            unit(self.activation_threshold),
            "must lie in [0, 1]",
        )?;
        check(
            "habituation-threshold",
            self.habituation_threshold,
            unit(self.habituation_threshold),
            "must lie in [0, 1]",
        )?;
        check(
            "kappa",
            self.kappa,
            self.kappa >= 1.0,
            "must be at least 1 (habituation decays towards 1 - 1/kappa)",
        )?;
        for (field, tau) in [("tau-b", self.tau_b), ("tau-n", self.tau_n)] {
            // tau * kappa <= 1 keeps h monotone inside [1 - 1/kappa, 1].
            check(
                field,
                tau,
                tau >= 0.0 && tau * self.kappa <= 1.0,
                "must lie in [0, 1/kappa]",
            )?;
        }
        check("eps-b", self.eps_b, unit(self.eps_b), "must lie in [0, 1]")?;
        check("eps-n", self.eps_n, unit(self.eps_n), "must lie in [0, 1]")?;
        check("beta", self.beta, unit(self.beta), "must lie in [0, 1]")?;
        check(
            "new-node-factor",
            self.new_node_factor,
            unit(self.new_node_factor),
            "must lie in [0, 1]",
        )?;
        if let Some(max) = self.max_nodes
            && max < 2
        {
            return Err(InvalidParam {
                field: "max-nodes",
                value: max.to_string(),
                reason: "must be at least 2 (a map starts with two neurons)",
            });
        }
        if self.contexts > 64 {
            return Err(InvalidParam {
                field: "contexts",
                value: self.contexts.to_string(),
                reason: "must be at most 64",
            });
        }
        Ok(())
    }

    /// The context coefficients alpha_k = e^{-k} / sum_{j=0..K} e^{-j}.
    pub fn alphas(&self) -> Vec<f64> {
        let raw: Vec<f64> = (0..=self.contexts).map(|k| (-(k as f64)).exp()).collect();
        let total: f64 = raw.iter().sum();
        raw.into_iter().map(|a| a / total).collect()
    }
}

/// What a network's parameters start from before overrides: a preset or one
/// of the paper's models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ParamBase {
    /// [`Preset::Reference`].
    Reference,
    /// [`Preset::Paper`] (the Perception-GWR row).
    Paper,
    /// [`PaperModel::PerceptionGwr`].
    PerceptionGwr,
    /// [`PaperModel::AffectiveMemory`].
    AffectiveMemory,
    /// [`PaperModel::TimePerception`].
    TimePerception,
    /// [`PaperModel::SocialConditioning`].
    SocialConditioning,
    /// [`PaperModel::Mood`].
    Mood,
}

impl ParamBase {
    /// The base's name as scenarios and the CLI spell it.
    pub fn name(self) -> &'static str {
        match self {
            ParamBase::Reference => "reference",
            ParamBase::Paper => "paper",
            ParamBase::PerceptionGwr => "perception-gwr",
            ParamBase::AffectiveMemory => "affective-memory",
            ParamBase::TimePerception => "time-perception",
            ParamBase::SocialConditioning => "social-conditioning",
            ParamBase::Mood => "mood",
        }
    }

    /// The base parameters.
    pub fn params(self) -> GwrParams {
        match self {
            ParamBase::Reference => Preset::Reference.params(),
            ParamBase::Paper => Preset::Paper.params(),
            ParamBase::PerceptionGwr => PaperModel::PerceptionGwr.params(),
            ParamBase::AffectiveMemory => PaperModel::AffectiveMemory.params(),
            ParamBase::TimePerception => PaperModel::TimePerception.params(),
            ParamBase::SocialConditioning => PaperModel::SocialConditioning.params(),
            ParamBase::Mood => PaperModel::Mood.params(),
        }
    }
}

/// Values that replace a base's parameters; shared by the CLI flags and the
/// scenario files, so both spell every parameter the same way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct ParamOverrides {
    /// K.
    pub contexts: Option<usize>,
    /// a_T.
    pub activation_threshold: Option<f64>,
    /// h_T.
    pub habituation_threshold: Option<f64>,
    /// tau_b.
    pub tau_b: Option<f64>,
    /// tau_n.
    pub tau_n: Option<f64>,
    /// kappa.
    pub kappa: Option<f64>,
    /// epsilon_b.
    pub eps_b: Option<f64>,
    /// epsilon_n.
    pub eps_n: Option<f64>,
    /// beta.
    pub beta: Option<f64>,
    /// Maximum edge age.
    pub max_age: Option<u32>,
    /// Largest number of neurons.
    pub max_nodes: Option<usize>,
    /// New-neuron factor.
    pub new_node_factor: Option<f64>,
    /// Distance measure.
    pub distance: Option<Distance>,
    /// Context rule.
    pub context_rule: Option<ContextRule>,
    /// Edge aging.
    pub aging: Option<EdgeAging>,
    /// Pruning.
    pub pruning: Option<Pruning>,
    /// Isolated-neuron removal.
    pub isolated: Option<IsolatedRemoval>,
    /// BMU habituation versus update order.
    pub bmu_order: Option<BmuOrder>,
}

impl ParamOverrides {
    /// `base` with every given value replaced.
    pub fn apply(&self, base: GwrParams) -> GwrParams {
        let o = base.options;
        GwrParams {
            contexts: self.contexts.unwrap_or(base.contexts),
            activation_threshold: self
                .activation_threshold
                .unwrap_or(base.activation_threshold),
            habituation_threshold: self
                .habituation_threshold
                .unwrap_or(base.habituation_threshold),
            tau_b: self.tau_b.unwrap_or(base.tau_b),
            tau_n: self.tau_n.unwrap_or(base.tau_n),
            kappa: self.kappa.unwrap_or(base.kappa),
            eps_b: self.eps_b.unwrap_or(base.eps_b),
            eps_n: self.eps_n.unwrap_or(base.eps_n),
            beta: self.beta.unwrap_or(base.beta),
            max_age: self.max_age.unwrap_or(base.max_age),
            max_nodes: self.max_nodes.or(base.max_nodes),
            new_node_factor: self.new_node_factor.unwrap_or(base.new_node_factor),
            options: GwrOptions {
                distance: self.distance.unwrap_or(o.distance),
                context_rule: self.context_rule.unwrap_or(o.context_rule),
                aging: self.aging.unwrap_or(o.aging),
                pruning: self.pruning.unwrap_or(o.pruning),
                isolated: self.isolated.unwrap_or(o.isolated),
                bmu_order: self.bmu_order.unwrap_or(o.bmu_order),
            },
        }
    }
}
