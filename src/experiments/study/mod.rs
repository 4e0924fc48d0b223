//! The paper's user study ("User Study", its table "Quantitative Analysis")
//! with simulated participants.
//!
//! A between-group study: every participant belongs to one condition group,
//! Patient High-arousal (patient time perception and excitatory social
//! conditioning) or Impatient Low-arousal (impatient and inhibitory). Each
//! participant first does an introduction round: the robot asks how excited
//! they are to take part, and what it perceives builds the participant's
//! affective memory and the robot's mood (a robot with no core, as the
//! paper's baseline). Both sub-conditions start from a copy of that mood.
//! Then the participant negotiates twice, in an order drawn for them: once
//! with the baseline robot (No Core) and once with the group's robot. The
//! participant's memory and history (the offers seen, their anger) carry
//! over from the first negotiation to the second, which is why the order is
//! drawn.
//!
//! All participants are users in one World and negotiate side by side:
//! every chunk runs the affect schedule and then the negotiation schedule,
//! as in any session run. The robots play the pre-trained policy, frozen
//! (the paper used its pre-trained model; its cores are frozen too).

pub mod analysis;
mod experiment;
mod files;
pub mod findings;
pub mod live;
mod report;
mod run;
mod spec;

pub use experiment::{Study, StudySummary};

pub use analysis::*;
pub(crate) use files::write_outputs;
pub use report::{estimate_text, g_text, live_table_section, report_section};
pub use run::*;
pub use spec::*;
