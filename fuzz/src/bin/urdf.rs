//! cargo-afl target: the urdf reader (see src/entry.rs).
#[path = "../entry.rs"]
mod entry;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        entry::urdf(data);
    });
}
