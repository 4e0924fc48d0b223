//! Pre-training the negotiation policy (run with `cargo bench --bench
//! negotiation`):
//!
//! - `ddpg_update`: one DDPG learning step (a minibatch of 64 through the
//!   critic and the actor, both Adam steps, both soft updates).
//! - `pretrain_300_episodes`: 300 episodes of the offline environment with
//!   learning from the first 500 transitions on (scale linearly for the
//!   scenario's 3,000).

use affcore::experiments::pretrain::{PretrainSpec, pretrain};
use affcore::learning::ddpg::{Ddpg, DdpgConfig};
use affcore_components::negotiation::{PretrainEpisode, random_starts};
use divan::Bencher;

fn main() {
    divan::main();
}

fn spec(episodes: usize) -> PretrainSpec {
    toml::from_str(&format!("perception = \"p\"\nepisodes = {episodes}\n")).expect("spec")
}

#[divan::bench]
fn ddpg_update(bencher: Bencher) {
    let spec = spec(1);
    let mut ddpg = Ddpg::new(DdpgConfig::default());
    let starts = random_starts(100, 1);
    let mut seed = 0;
    // Fill the buffer past the warm-up so that every observation learns.
    while ddpg.replay.len() < 1000 {
        let mut e = PretrainEpisode::new(spec.env, starts[seed as usize % 100], seed);
        while e.outcome.is_none() {
            let a = ddpg.random_action();
            ddpg.replay.push(e.step(a, &spec.rewards));
        }
        seed += 1;
    }
    let t = ddpg.replay.sample(
        1,
        &mut rand_chacha::rand_core::SeedableRng::seed_from_u64(3),
    )[0];
    bencher.bench_local(|| ddpg.observe(t));
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn pretrain_300_episodes(bencher: Bencher) {
    let spec = spec(300);
    let starts = random_starts(500, 1);
    bencher.bench_local(|| {
        pretrain(&spec, &starts, 9, |_| {})
            .expect("trains")
            .ddpg
            .updates
    });
}
