//! `coreg`: the command-line face of the project.

mod cli;

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, which turns `coreg ... | head` into a panic on the
    // next print; a command-line tool should just stop.
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::main()
}
