//! docs/cases.md, case 4: jet buckling. A round jet (D = 10 mm, U = 0.5 m/s) falls H = 8 D onto a
//! plate; Cruickshank (1988): it buckles for Re = U D / nu < 1.2 and H/D > 7.2.
//!
//! Buckling measure (docs/cases.md, case 4): cut the falling jet into horizontal slices D/2 thick between
//! 1.5 D above the plate and 1 D below the nozzle; in each slice take the horizontal offset of
//! the fluid's centroid from the nozzle axis; the measure is the largest offset over D. A
//! straight jet stays near 0; buckling when it exceeds 0.5. Bounds: Re = 0.25 buckles, Re = 2
//! does not. The Cross jet (nu0 as the Re = 0.25 one) is reported against it.

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::{Outcome, SideViews};
use crate::plot::{side_views, xy, Series};
use crate::report;
use sprue::io::Summary;
use sprue::particles::kind;
use sprue::run::{run, Progress, RunOptions};
use sprue::{Scene, Simulation};
use std::fmt::Write;
use std::path::{Path, PathBuf};

const OUT: &str = "target/validation/jet";
const D: f64 = 0.01;
const H: f64 = 0.08;

/// The lowest melt particle's height above the plate, and the mean kinematic viscosity and
/// downward speed of the melt at mid-height (4 D to 6 D above the plate), where the column
/// falls freely: what shear thinning changes.
fn column_state(sim: &Simulation) -> (f64, f64, f64) {
    let f = sim.fluid();
    let mu = sim.dynamic_viscosity();
    let (mut lowest, mut nu, mut w, mut n) = (f64::MAX, 0.0, 0.0, 0usize);
    for (i, (p, &k)) in f.pos.iter().zip(&f.kind).enumerate() {
        if k != kind::FLUID {
            continue;
        }
        let z = p.z as f64;
        lowest = lowest.min(z);
        if (4.0 * D..6.0 * D).contains(&z) {
            nu += (mu[i] / f.rho[i]) as f64;
            w -= f.vel[i].z as f64;
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    (lowest, nu / n, w / n)
}

/// The buckling measure of the current state.
pub fn buckling_measure(sim: &Simulation) -> f64 {
    let f = sim.fluid();
    let (axis, _) = sim.gate().expect("a jet scene has a nozzle gate");
    let (ax, ay) = (axis.x as f64, axis.y as f64);
    let (z0, z1) = (1.5 * D, H - D);
    let n = ((z1 - z0) / (0.5 * D)).round() as usize;
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); n];
    for (p, &k) in f.pos.iter().zip(&f.kind) {
        let z = p.z as f64;
        if k != kind::FLUID || z < z0 || z >= z1 {
            continue;
        }
        let s = (((z - z0) / (0.5 * D)) as usize).min(n - 1);
        sums[s].0 += p.x as f64;
        sums[s].1 += p.y as f64;
        sums[s].2 += 1;
    }
    sums.iter()
        .filter(|s| s.2 > 0)
        .map(|s| (s.0 / s.2 as f64 - ax).hypot(s.1 / s.2 as f64 - ay))
        .fold(0.0, f64::max)
        / D
}

/// The jets, each with its label and scene.
const JETS: [(&str, &str); 3] = [
    ("Newtonian Re = 0.25", "molds/jet_buckling.json"),
    ("Newtonian Re = 2", "molds/jet_buckling_re2.json"),
    ("Cross (nu0 as Re = 0.25)", "molds/jet_buckling_cross.json"),
];

/// (time, buckling measure) per frame.
type Samples = Vec<(f64, f64)>;

/// (time, lowest melt height, mid-height nu, mid-height downward speed) per frame.
type Column = Vec<(f64, f64, f64, f64)>;

/// The three jets: the report with the Cross jet explained, the buckling bounds and results.
pub fn run_suite(_full: bool) -> anyhow::Result<Outcome> {
    let mut md = String::from("# Jet buckling (docs/cases.md, case 4)\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let _ = writeln!(
        md,
        "| jet | particles | steps | wall time (s) | largest measure | onset (measure > 0.5), s | reaches the plate, s | mid-height nu, m^2/s | mid-height speed, m/s |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut series = Vec::new();
    let mut found = Vec::new();
    let mut results = Vec::new();
    for (i, (label, file)) in JETS.iter().enumerate() {
        let (summary, samples, figures) = jet_run(label, file)?;
        write_row(&mut md, label, &summary, &figures);
        let JetFigures {
            largest,
            onset,
            reached,
            nu_mid,
            w_mid,
            ..
        } = figures;
        results.push(serde_json::json!({"jet": label, "largest_measure": largest, "onset_s": onset, "reaches_plate_s": reached, "mid_height_nu": nu_mid, "mid_height_speed": w_mid, "samples": samples, "wall_time_s": summary.wall_time_s, "steps": summary.steps}));
        series.push(Series {
            label: label.to_string(),
            points: samples.clone(),
            markers: false,
            colour: i,
        });
        found.push(figures);
    }
    xy(
        &PathBuf::from(OUT).join("buckling.svg"),
        "buckling measure: largest centroid offset of a slice over D",
        ("t (s)", "offset / D"),
        &series,
        false,
    )?;
    let checks = buckling_checks(&found);
    let _ = writeln!(
        md,
        "\n![buckling](buckling.svg)\n\nSide views: ![Re 0.25](side_jet_buckling.svg) ![Re 2](side_jet_buckling_re2.svg) ![Cross](side_jet_buckling_cross.svg)\n\n{}\n\nFrames (ParaView): `{OUT}/<scene>/particles.pvd`.",
        cross_explained(&found[0], &found[2]),
    );
    Outcome::finish("jet", OUT, md, checks, results)
}

/// Runs the jet of `file`, measuring every frame and drawing its side views; returns the
/// summary, the buckling measure over time and the jet's figures.
fn jet_run(label: &str, file: &str) -> anyhow::Result<(Summary, Samples, JetFigures)> {
    let scene = Scene::load(Path::new(file), &[])?;
    let nu0 = scene.material.viscosity.nu_max() as f64;
    let out = PathBuf::from(OUT).join(Path::new(file).file_stem().unwrap());
    let mut samples: Samples = Vec::new();
    let mut column: Column = Vec::new();
    let t_end = scene.time.t_end as f64;
    let dx = scene.geometry.dx as f64;
    let mut views = SideViews::at(&[0.2, 0.4, 0.6, 0.8, 1.0].map(|f| f * t_end));
    let opts = RunOptions {
        out_dir: Some(out),
        progress: Progress::Auto,
        ..Default::default()
    };
    let summary = run(scene, &opts, |sim| {
        samples.push((sim.time() as f64, buckling_measure(sim)));
        let (lowest, nu, w) = column_state(sim);
        column.push((sim.time() as f64, lowest, nu, w));
        views.offer(sim);
    })?;
    let stem = Path::new(file).file_stem().unwrap().to_string_lossy();
    side_views(
        &PathBuf::from(OUT).join(format!("side_{stem}.svg")),
        &format!("{label}: side view along y"),
        &views.frames,
        (-0.04, 0.04),
        (0.0, H),
        dx,
        1.5,
    )?;
    let figures = JetFigures::of(&samples, &column, dx, nu0);
    Ok((summary, samples, figures))
}

/// A jet's row of the report's table and its metric line.
fn write_row(md: &mut String, label: &str, summary: &Summary, f: &JetFigures) {
    let JetFigures {
        largest,
        onset,
        reached,
        nu_mid,
        w_mid,
        ..
    } = *f;
    let _ = writeln!(
        md,
        "| {label} | {} | {} | {:.0} | {largest:.3} | {} | {} | {nu_mid:.2e} | {w_mid:.3} |",
        summary.particles.fluid,
        summary.steps,
        summary.wall_time_s,
        onset.map_or("none".into(), |t| format!("{t:.3}")),
        reached.map_or("never".into(), |t| format!("{t:.3}")),
    );
    println!(
        "metric jet case={label:?} largest={largest:.4} onset={onset:?} wall_s={:.1}",
        summary.wall_time_s
    );
}

/// Re = 0.25 buckles and Re = 2 does not.
fn buckling_checks(found: &[JetFigures]) -> Vec<(String, bool)> {
    vec![
        (
            format!(
                "Re = 0.25 buckles (largest measure {:.3} > 0.5)",
                found[0].largest
            ),
            found[0].largest > 0.5,
        ),
        (
            format!(
                "Re = 2 does not buckle (largest measure {:.3} <= 0.5)",
                found[1].largest
            ),
            found[1].largest <= 0.5,
        ),
    ]
}

/// What a jet run gives the report.
#[derive(Clone, Copy)]
struct JetFigures {
    /// Largest buckling measure, over D.
    largest: f64,
    /// First frame time with a measure above 0.5, s.
    onset: Option<f64>,
    /// First frame time with melt within 2 dx of the plate, s.
    reached: Option<f64>,
    /// Mean kinematic viscosity at mid-height from 0.1 s on, m^2/s.
    nu_mid: f64,
    /// Mean downward speed at mid-height from 0.1 s on, m/s.
    w_mid: f64,
    /// The scene's nu0 (its largest viscosity), m^2/s.
    nu0: f64,
}

impl JetFigures {
    /// The figures of a run's buckling measure `samples` and `column` states, at spacing `dx`
    /// with the scene's `nu0`.
    fn of(samples: &[(f64, f64)], column: &[(f64, f64, f64, f64)], dx: f64, nu0: f64) -> Self {
        let largest = samples.iter().map(|s| s.1).fold(0.0, f64::max);
        let onset = samples.iter().find(|s| s.1 > 0.5).map(|s| s.0);
        // The jet reaches the plate when its lowest melt particle is within 2 dx of it.
        let reached = column.iter().find(|c| c.1 < 2.0 * dx).map(|c| c.0);
        // Mid-height viscosity and speed, averaged over the frames from 0.1 s to the end.
        let falling: Vec<_> = column.iter().filter(|c| c.0 >= 0.1 && c.2 > 0.0).collect();
        let k = falling.len().max(1) as f64;
        let nu_mid = falling.iter().map(|c| c.2).sum::<f64>() / k;
        let w_mid = falling.iter().map(|c| c.3).sum::<f64>() / k;
        Self {
            largest,
            onset,
            reached,
            nu_mid,
            w_mid,
            nu0,
        }
    }
}

/// The Cross jet against the Newtonian nu0 jet, explained from the measured figures: shear
/// thinning lowers the column's viscosity, so it falls faster, and its local Reynolds number
/// `w D / nu` rises toward Cruickshank's limit of 1.2, above which a jet does not buckle.
fn cross_explained(newtonian: &JetFigures, cross: &JetFigures) -> String {
    let when = |t: Option<f64>, never: &str| t.map_or(never.to_string(), |t| format!("{t:.3} s"));
    let re = |f: &JetFigures| f.w_mid * D / f.nu_mid;
    let (re_n, re_c) = (re(newtonian), re(cross));
    let onset = match (cross.onset, newtonian.onset) {
        (Some(c), Some(n)) if c > n => "later",
        (Some(c), Some(n)) if c < n => "earlier",
        (Some(_), Some(_)) => "at the same time",
        (Some(_), None) => "where the Newtonian jet does not",
        (None, Some(_)) => "not at all",
        (None, None) => "no more than the Newtonian jet",
    };
    let amplitude = if cross.largest < newtonian.largest {
        "less"
    } else {
        "more"
    };
    format!(
        "Cross against the Newtonian nu0 jet: largest measure {:.3} against {:.3}, onset {} against {}: \
         the Cross jet buckles {onset}, and {amplitude} by t = 0.5 s. Why: the falling column is \
         stretched (and sheared where it leaves the nozzle), and the Cross melt thins there: its \
         mean viscosity at mid-height is {:.2e} m^2/s, {:.0} % of nu0, so the column resists its own \
         weight less, falls at {:.3} m/s against {:.3} m/s and reaches the plate at {} against {}. \
         Its local Reynolds number at mid-height, w D / nu, is {re_c:.2} against {re_n:.2}: nearer \
         Cruickshank's limit of 1.2, beyond which inertia keeps a jet straight. A faster, thinner \
         column is compressed harder where it lands, which works the other way; the measured onset \
         and amplitude say which wins.",
        cross.largest,
        newtonian.largest,
        when(cross.onset, "none"),
        when(newtonian.onset, "none"),
        cross.nu_mid,
        100.0 * cross.nu_mid / cross.nu0,
        cross.w_mid,
        newtonian.w_mid,
        when(cross.reached, "never"),
        when(newtonian.reached, "never"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sentence from the measured run at D/dx = 8 (docs/validation.md, jet buckling): the
    /// Cross jet buckles later and less.
    #[test]
    fn cross_explanation_follows_the_figures() {
        let figures = |largest, onset, reached, nu_mid, w_mid| JetFigures {
            largest,
            onset: Some(onset),
            reached: Some(reached),
            nu_mid,
            w_mid,
            nu0: 2.0e-2,
        };
        let newtonian = figures(0.884, 0.400, 0.250, 2.0e-2, 0.298);
        let cross = figures(0.503, 0.475, 0.200, 1.66e-2, 0.459);
        let text = cross_explained(&newtonian, &cross);
        println!("{text}");
        assert!(text.contains("buckles later, and less"), "{text}");
        assert!(text.contains("83 % of nu0"), "{text}");
        assert!(text.contains("is 0.28 against 0.15"), "{text}");
        let text = cross_explained(&cross, &newtonian);
        assert!(text.contains("buckles earlier, and more"), "{text}");
    }
}
