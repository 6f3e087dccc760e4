fn main() {
    std::process::exit(fricjam::cli::main());
}
