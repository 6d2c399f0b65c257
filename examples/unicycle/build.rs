fn main() {
    tsov_build::compile("model/unicycle.nmpc");
}
