//! The `casteljau` command-line tool.
fn main() {}
