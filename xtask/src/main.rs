//! `cargo xtask`: the project's own tasks: validation suites, benchmarks, stress sweeps, mold generation.
//!
//! Follows rust-analyzer's xtask: arguments parsed by hand, the working directory moved to the
//! workspace root, one file per subcommand.

mod bench;
mod molds;
mod plot;
mod report;
mod stress;
mod validate;

use std::path::PathBuf;

const USAGE: &str = "\
usage: cargo xtask <task> [options]

tasks:
  validate [SUITE...] [--full]   run validation suites against closed-form solutions and write
                                 target/validation/<suite>/report.md with SVG plots; exits
                                 non-zero when a case misses its bound.
                                 suites: poiseuille, filling, drop, jet, dambreak, implicit
                                 (default: all)
                                 --full  add the fine resolutions (R/dx = 24, 32; dx = 0.25 mm)
                                 --res=20,40  the drop's resolutions D/dx
                                 --dx=0.0085 --t-end=0.4  the dam break's spacing and end time
                                 --case=martin_moyce|kleefsman|pillar  one dam-break case
                                 --case=thin_plate  the implicit suite's thin plate alone
                                 --case=pipes  the implicit suite's very viscous pipes alone
                                 --case=strip, --case=strip_cross  its strip, Newtonian or Cross, alone
                                 --case=strip_front  the Newtonian strip's first 16 mm at 4, 8, 16 across
  bench [SUITE...] [--full]      benchmarks (they measure, never assert): target/bench/report.md
                                 suites: throughput, savings, precision, mesh (default: all)
                                 --full  longer timings, R/dx up to 32
                                 --case=dam --threads=2  throughput of one case and thread count
  stress [RUN...]                stability sweeps (CFL, inflow speed, viscosity, artificial terms,
                                 long runs): target/stress/report.md; fails only on a panic or hang
  molds                          regenerate the generated molds (thin_plate, z_mold, strip, dam_break, kleefsman)
";

/// The value of the option `key` (written `--key=`) among `args`, parsed; `None` when absent.
fn flag<T>(args: &[String], key: &str) -> anyhow::Result<Option<T>>
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    match args.iter().find_map(|a| a.strip_prefix(key)) {
        Some(v) => v
            .parse()
            .map(Some)
            .map_err(|e| anyhow::anyhow!("{key}{v}: {e}")),
        None => Ok(None),
    }
}

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf();
    std::env::set_current_dir(&root)?;
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("validate") => validate::main(&args[1..]),
        Some("molds") => molds::main(&args[1..]),
        Some("bench") => bench::main(&args[1..]),
        Some("stress") => stress::main(&args[1..]),
        Some("help") | Some("--help") | Some("-h") | None => {
            print!("{USAGE}");
            Ok(())
        }
        Some(other) => {
            eprint!("unknown task `{other}`\n\n{USAGE}");
            std::process::exit(2)
        }
    }
}
