//! The learned models besides the GWR family: the DDPG negotiation policy
//! and its file, the negotiation sessions that train and play it, and the
//! MCCNN.

pub mod ddpg;
pub mod mccnn;
pub mod policy_file;
pub mod sessions;
