//! Files in and out: CSV samples, network and tensor files, WAV and image
//! front ends, MCAP recordings (JSON or ROS 2 CDR) and their recovery, NICO's command sink,
//! figures, and writing each output completely or not at all.

pub mod csv;
#[cfg(feature = "live")]
pub mod gate;
pub mod live;
pub mod media;
pub mod nico;
pub mod output;
pub mod plots;
pub mod readback;
pub mod recording;
pub mod recover;
#[cfg(any(feature = "live", feature = "serve"))]
pub mod refuse;
pub mod ros2;
pub mod tensor_file;
#[cfg(any(feature = "live", feature = "serve"))]
pub mod token;

/// Loads a network file as `affcore_gwr::file::load` does, refusing a file
/// too large for the memory the process has
/// ([`crate::resources::read_whole`]).
pub fn load_network<F: affcore_gwr::Real>(
    path: &std::path::Path,
) -> Result<affcore_gwr::Network<F>, affcore_gwr::file::FileError> {
    let text = crate::resources::read_whole_string(path)
        .map_err(|e| affcore_gwr::file::FileError::io(path, e))?;
    affcore_gwr::file::parse::<F>(&text, path)
}
