//! cargo-afl target: the task reader (see src/entry.rs).
#[path = "../entry.rs"]
mod entry;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        entry::task(data);
    });
}
