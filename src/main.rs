//! `atiim`: the workbench's one binary. Everything happens in the library.

fn main() {
    // A closed pipe (`atiim report 2>&1 | head -1`) ends the program quietly, as it
    // ends other Unix tools, instead of a panic in `println!` (Rust ignores SIGPIPE
    // by default). Every report file is written whole or not at all (io::atomic).
    #[cfg(target_os = "linux")]
    // SAFETY: restoring the default action of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(atiim::cli::main());
}
