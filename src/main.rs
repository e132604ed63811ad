//! The `granfluid` binary: command-line front end of the library.

mod cli;

fn main() {
    if let Err(e) = cli::main_entry() {
        // The whole chain of causes, one line, without a backtrace: errors here are the user's
        // input or environment, and their messages name what to fix.
        eprintln!("error: {e:#}");
        std::process::exit(cli::exit_code(&e));
    }
}
