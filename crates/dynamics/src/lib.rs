//! graspsynth dynamics crate.
