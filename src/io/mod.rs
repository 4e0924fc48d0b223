//! Files in and out: CSV samples, network and tensor files, WAV and image
//! front ends, MCAP recordings (JSON or ROS 2 CDR) and their recovery, NICO's command sink,
//! figures, and writing each output completely or not at all.

pub mod csv;
pub mod live;
pub mod media;
pub mod nico;
pub mod output;
pub mod plots;
pub mod recording;
pub mod recover;
pub mod ros2;
pub mod tensor_file;
