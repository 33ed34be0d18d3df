//! `inbetween`: with no arguments, the editor; with a subcommand, the batch interface.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = inbetween::cli::Cli::parse();
    match inbetween::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
