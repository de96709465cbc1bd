//! cargo-afl target: the obj reader (see src/entry.rs).
#[path = "../entry.rs"]
mod entry;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        entry::obj(data);
    });
}
