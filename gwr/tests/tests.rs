//! The crate's one test binary: the specification's golden cases, the
//! options on which the sources disagree, properties over random
//! parameters, and network files. Tests of one module sit at the bottom of
//! its file.

mod cases;
mod common;
mod files;
mod golden;
mod options;
mod properties;
