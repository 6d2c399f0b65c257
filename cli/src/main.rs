//! The `tsov` command line.
fn main() {}
