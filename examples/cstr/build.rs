fn main() {
    tsov_build::compile("model/cstr.nmpc");
}
