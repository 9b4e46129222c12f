//! `host-sim`: see the crate docs and README.md.

fn main() {
    if let Err(e) = host_sim::cli::main_with(std::env::args_os()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
