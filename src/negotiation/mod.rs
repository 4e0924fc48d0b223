//! The negotiation: the DDPG policy (burn), its file, and its offline
//! pre-training.

pub mod ddpg;
pub mod policy_file;
pub mod pretrain;
pub mod sessions;
