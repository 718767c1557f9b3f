//! The `cloudref` command: a thin front over the library. It parses
//! arguments, calls the library, and reports. No algorithm lives here.
//!
//! Exit codes: 0 success; 1 a check failed (e.g. `compare` found the images
//! differ beyond tolerance); 2 an error (bad input, bad flag, I/O).

mod cli;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
