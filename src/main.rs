//! `coreg`: the command-line face of the project.

mod cli;

fn main() -> std::process::ExitCode {
    coreg::os::signals::default_sigpipe();
    cli::main()
}
