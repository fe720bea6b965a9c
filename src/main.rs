//! `espm-post`: the command line. Parses arguments, calls one library function per
//! subcommand, and maps errors to the exit code in one place.

use clap::Parser;

fn main() {
    let cli = espm::cli::Cli::parse();
    if let Err(err) = espm::cli::run(cli) {
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}
