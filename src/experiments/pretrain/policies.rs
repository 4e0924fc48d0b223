//! The policies the study and the crowd play: the file their section
//! names, or the one the pre-training saved; and, with
//! `personal-policies = true`, each personality's own beside it.

use std::path::{Path, PathBuf};

use affcore_components::affective_core::CoreCondition;
use anyhow::{Context as _, Result, bail};

use super::{Pretrain, personal_policy_file};
use crate::engine::experiment::{Context, Plan};
use crate::learning::policy_file::PolicyFile;

/// The policy file the pre-training saved, which it leaves for the
/// experiments after it.
#[derive(Clone, Debug)]
pub struct PretrainedPolicy(pub PathBuf);

/// The policy file an experiment plays: the one its section names
/// (relative to the scenario's folder), else the pre-training's.
pub(crate) fn policy(cx: &Context<'_>, named: Option<&Path>, what: &str) -> Result<PathBuf> {
    match (named, cx.provided::<PretrainedPolicy>()) {
        (Some(file), _) => Ok(cx.dir.join(file)),
        (None, Some(policy)) => Ok(policy.0.clone()),
        (None, None) => bail!("the {what} has no policy to play"),
    }
}

/// The personalities' own policies beside `policy`, for the conditions
/// among `conditions` that play one: each condition, its file and the
/// policy loaded from it.
pub(crate) fn personal_policies(
    policy: &Path,
    conditions: &[String],
    what: &str,
) -> Result<Vec<(CoreCondition, PathBuf, PolicyFile)>> {
    let device = crate::learning::ddpg::learning_device();
    personal_conditions(conditions)
        .into_iter()
        .map(|name| {
            let file = personal_policy_file(policy, name);
            if !file.is_file() {
                bail!(
                    "the {what}'s condition {name:?} has no policy of its own ({}: no such \
                     file)",
                    file.display()
                );
            }
            let condition = CoreCondition::named(name)
                .ok_or_else(|| anyhow::anyhow!("unknown condition {name:?}"))?;
            let loaded = crate::learning::policy_file::load(&file, &device)?;
            Ok((condition, file, loaded))
        })
        .collect()
}

/// Checks the policy a section plays: the saved file its `policy` field
/// names, opened and checked as the run will load it (names, shapes,
/// values, its step), or else the scenario's `[pretrain]`.
pub(crate) fn check_policy(plan: &Plan<'_>, section: &str, named: Option<&Path>) -> Result<()> {
    let source = plan.source.display();
    match named {
        Some(file) => {
            let path = plan.dir.join(file);
            if !path.is_file() {
                bail!(
                    "{source}: field `{section}.policy` = {:?}: no such file ({})",
                    file.display().to_string(),
                    path.display()
                );
            }
            let device = crate::learning::ddpg::learning_device();
            crate::learning::policy_file::load(&path, &device)
                .map(|_| ())
                .with_context(|| format!("field `{section}.policy`"))
                .with_context(|| format!("{source}: section `{section}`"))
        }
        None if plan.spec::<Pretrain>().is_none() => bail!(
            "{source}: section `{section}`: no policy; name a saved one in \
             `{section}.policy` or add a `[pretrain]` section"
        ),
        None => Ok(()),
    }
}

/// Checks the personalities' own policies a section with
/// `personal-policies = true` plays: beside a named policy, each
/// condition's file (opened as the run will load it); else each
/// condition in `pretrain.personalities`.
pub(crate) fn check_personal_policies(
    plan: &Plan<'_>,
    section: &str,
    named: Option<&Path>,
    conditions: &[String],
) -> Result<()> {
    let source = plan.source.display();
    let field = format!("field `{section}.personal-policies` = true");
    for name in personal_conditions(conditions) {
        match named {
            Some(file) => {
                let path = personal_policy_file(&plan.dir.join(file), name);
                if !path.is_file() {
                    bail!(
                        "{source}: {field}: condition {name:?} has no policy of its own \
                         beside `{section}.policy` (no such file: {})",
                        path.display()
                    );
                }
                let device = crate::learning::ddpg::learning_device();
                crate::learning::policy_file::load(&path, &device)
                    .map(|_| ())
                    .with_context(|| format!("{field}: the policy of {name:?}"))
                    .with_context(|| format!("{source}: section `{section}`"))?;
            }
            None => {
                let trained = plan
                    .spec::<Pretrain>()
                    .is_some_and(|p| p.personalities.iter().any(|q| q == name));
                if !trained {
                    bail!(
                        "{source}: {field}: condition {name:?} has no policy of its own; \
                         add it to `pretrain.personalities`, or name a saved policy with \
                         one beside it in `{section}.policy`"
                    );
                }
            }
        }
    }
    Ok(())
}

/// The conditions of `conditions` that play a policy of their own under
/// `personal-policies = true` (all but `no-core`), each once, in order.
pub fn personal_conditions(conditions: &[String]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for c in conditions {
        if c != "no-core" && !out.contains(&c.as_str()) {
            out.push(c);
        }
    }
    out
}
