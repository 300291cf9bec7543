//! The Newtonian strip's first 16 mm at 4, 8 and 16 across, against the fountain flow.
//!
//! Whether the gate pressure of the short melt converges to the physical reference, the
//! front's fountain flow, `G (x_melt + delta H - dx)`. 16 across (dx = 0.125 mm) is 168,000
//! melt particles at the end, about 15 minutes on 2 cores; a whole fill there would take hours.

use super::steps::Checks;
use super::strip::{self, StripRow, StripRuns};
use std::fmt::Write;

/// The largest deviation from the physical reference at one resolution: (particles across,
/// past 5 mm, past 10 mm).
type Worst = (f64, f64, f64);

/// Fills the strip's front region at each resolution, reports the deviations and checks
/// that they fall; returns each resolution's rows.
pub(super) fn run(md: &mut String, checks: &mut Checks) -> anyhow::Result<StripRuns> {
    let mut all = Vec::new();
    let mut worst = Vec::new();
    for dx in [5e-4, 2.5e-4, 1.25e-4] {
        let rows = strip::fill("molds/strip.json", dx, Some(0.16), md, checks)?;
        worst.push((
            (0.002 / dx).round(),
            deviation(&rows, 5e-3),
            deviation(&rows, 10e-3),
        ));
        all.push(rows);
    }
    write_worst(md, &worst);
    check(&worst, checks);
    Ok(all)
}

/// The largest deviation from the physical reference once the front is past `from`, on
/// either front: the melt's volume (`x_melt`, the front delta is written for) or the fill
/// map's (`x_front`), whichever is further; they differ where the melt behind the front draws
/// apart.
fn deviation(rows: &[StripRow], from: f64) -> f64 {
    rows.iter()
        .filter(|r| r[1] >= from)
        .map(|r| (r[5] - 1.0).abs().max((r[6] - 1.0).abs()))
        .fold(0.0, f64::max)
}

/// The deviations at each resolution: a table in the report and a metric line each.
fn write_worst(md: &mut String, worst: &[Worst]) {
    let _ = writeln!(
        md,
        "\n| across H | largest deviation from the physical reference past 5 mm, on x_melt or x_front | past 10 mm |\n|---|---|---|"
    );
    for (across, past5, past10) in worst {
        let _ = writeln!(
            md,
            "| {across} | {:.1} % | {:.1} % |",
            100.0 * past5,
            100.0 * past10
        );
        println!(
            "metric implicit case=strip_front across={across} past5={past5:.4} past10={past10:.4}"
        );
    }
}

/// The deviation past 10 mm falls from 8 to 16 across, and is within 5 % at 16 across.
fn check(worst: &[Worst], checks: &mut Checks) {
    let (w8, w16) = (worst[1], worst[2]);
    checks.push((
        format!(
            "strip_front: the deviation from the physical reference past 10 mm falls from 8 to 16 across ({:.1} % to {:.1} %)",
            100.0 * w8.2,
            100.0 * w16.2
        ),
        w16.2 < w8.2,
    ));
    checks.push((
        format!(
            "strip_front, 16 across: the gate pressure within 5 % of G (x + delta H - dx), x = x_melt or x_front, once the front is past 10 mm ({:.1} %; past 5 mm {:.1} %)",
            100.0 * w16.2,
            100.0 * w16.1
        ),
        w16.2 <= 0.05,
    ));
}
