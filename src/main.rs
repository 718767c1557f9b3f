//! The `cloudref` command: a thin front over the library. It parses
//! arguments, calls the library, and reports. No algorithm lives here.
//!
//! Exit codes: 0 success; 1 a check failed (e.g. `compare` found the images
//! differ beyond tolerance); 2 an error (bad input, bad flag, I/O).

mod cli;

use clap::Parser;

fn main() {
    // Rust ignores SIGPIPE, so a write to a closed pipe (`cloudref compare
    // … --json | head`) returns an error and `println!` panics. Restore the
    // default action: the process ends quietly when its reader has gone, as
    // Unix tools do. Files are written through a temporary name and renamed,
    // so no half-written output is left either way.
    #[cfg(unix)]
    // SAFETY: called before any other thread exists; SIG_DFL is a valid
    // action for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
