//! cargo-afl target: the table reader (see src/entry.rs).
#[path = "../entry.rs"]
mod entry;

fn main() {
    afl::fuzz!(|data: &[u8]| {
        entry::table(data);
    });
}
