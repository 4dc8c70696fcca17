//! `atiim`: the workbench's one binary. Everything happens in the library.

fn main() {
    std::process::exit(atiim::cli::main());
}
