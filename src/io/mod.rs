//! Files in and out: CSV samples, network and tensor files, WAV and image
//! front ends, MCAP recordings and their recovery, NICO's command sink,
//! figures, and writing each output completely or not at all.

pub mod csv;
pub mod media;
pub mod netfile;
pub mod nico;
pub mod output;
pub mod plots;
pub mod recording;
pub mod recover;
pub mod tensor_file;
