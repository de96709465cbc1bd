//! graspsynth model crate.
