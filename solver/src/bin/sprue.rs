//! The `sprue` binary: hands the process arguments to [`sprue::cli::main`].

fn main() {
    if let Err(e) = sprue::cli::main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
