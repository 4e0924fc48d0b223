//! Crowd sessions as systems: every chunk, all sessions step in parallel
//! (one task per session: its affect chunk and its negotiation), then their
//! offers become entities, in session order.

use affcore_components::Real;
use affcore_components::crowd::{CrowdSession, OfferEvent};
use affcore_components::negotiation::PlainActor;
use affcore_components::session::OfferMade;
use bevy_ecs::prelude::*;
use rayon::prelude::*;

/// The policy every crowd robot plays (frozen, as plain arrays).
#[derive(Resource, Clone, Debug)]
pub struct CrowdPolicy(pub PlainActor);

/// Step: every session that is not done runs one chunk, in parallel on the
/// current rayon pool. Each session touches only its own state.
pub fn step_crowd_sessions<F: Real>(
    policy: Res<CrowdPolicy>,
    mut sessions: Query<&mut CrowdSession<F>>,
) {
    let actor = &policy.0;
    let mut open: Vec<Mut<CrowdSession<F>>> =
        sessions.iter_mut().filter(|s| !s.is_done()).collect();
    open.par_iter_mut().for_each(|s| s.step(actor));
}

/// Offers: each session's answers update its offer entity and its new
/// offers are spawned, session by session in query order.
pub fn record_crowd_offers<F: Real>(
    mut commands: Commands,
    mut sessions: Query<(Entity, &mut CrowdSession<F>)>,
    mut offers: Query<&mut OfferMade>,
) {
    for (entity, mut session) in &mut sessions {
        if session.events.is_empty() {
            continue;
        }
        let events = std::mem::take(&mut session.events);
        for event in events {
            match event {
                OfferEvent::Answered(accepted) => {
                    if let Some(mut offer) = session.last_offer.and_then(|o| offers.get_mut(o).ok())
                    {
                        offer.accepted = Some(accepted);
                    }
                }
                OfferEvent::Made {
                    round,
                    split,
                    chunk,
                } => {
                    let id = commands
                        .spawn(OfferMade {
                            session: entity,
                            round,
                            split,
                            chunk,
                            accepted: None,
                        })
                        .id();
                    session.last_offer = Some(id);
                }
            }
        }
    }
}
