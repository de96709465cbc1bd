//! graspsynth CLI library: the commands, callable from tests.
