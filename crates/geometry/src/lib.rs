//! graspsynth geometry crate.
