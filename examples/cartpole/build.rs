fn main() {
    tsov_build::compile("model/cartpole.nmpc");
}
