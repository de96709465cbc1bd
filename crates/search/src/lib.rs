//! graspsynth search crate.
