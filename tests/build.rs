//! Build script of `tsov-tests`: compiles the model fixtures of `fixtures/` (the unicycle
//! and the cart-pole of the second-order tests) with the build API, as an embedding crate
//! would.

fn main() {
    tsov_build::Builder::new()
        .spec("fixtures/unicycle.nmpc")
        .spec("fixtures/cartpole.nmpc")
        .compile();
}
