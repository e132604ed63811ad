//! The `granfluid` binary: command-line front end of the library.

mod cli;

fn main() -> anyhow::Result<()> {
    cli::main_entry()
}
