//! The learned models besides the GWR family: the DDPG negotiation policy
//! and its file, and the MCCNN. The negotiation sessions that train and
//! play the policy run in the World: [`crate::engine::sessions`].

pub mod ddpg;
pub mod mccnn;
pub mod policy_file;
