//! docs/cases.md, cases 5 and 6: filling the thin plate and the Z-shaped mold.
//!
//! Bounds: fill time within 5 % of V/Q; the mass in the cavity equals the mass released
//! through the gate, which equals rho0 Q t to within one buffer layer; no fluid particle outside
//! the cavity by more than dx/2; the thin plate's front symmetric about y = 0 (front positions on
//! the two sides within 2 dx); the Z mold filled (its front turned both corners).

#![allow(clippy::unnecessary_cast)] // Real -> f64 casts matter with the f32 feature.

use super::Outcome;
use crate::report;
use sprue::io::{FillSummary, Summary};
use sprue::math::Real;
use sprue::particles::kind;
use sprue::run::{run, Progress, RunOptions};
use sprue::scene::Inflow;
use sprue::{Scene, Simulation};
use std::fmt::Write;
use std::path::{Path, PathBuf};

const OUT: &str = "target/validation/filling";

/// Inside a union of axis-aligned boxes (mm, z in [0, 2]), expanded by `tol` mm.
fn inside(boxes: &[[f64; 4]], p: [f64; 3], tol: f64) -> bool {
    let [x, y, z] = p.map(|c| c * 1e3);
    (-tol..=2.0 + tol).contains(&z)
        && boxes
            .iter()
            .any(|b| x >= b[0] - tol && x <= b[1] + tol && y >= b[2] - tol && y <= b[3] + tol)
}

struct Case {
    name: &'static str,
    scene: &'static str,
    /// x0, x1, y0, y1 of the cavity's boxes, mm.
    boxes: &'static [[f64; 4]],
    expected_fill: f64,
    symmetric: bool,
}

const CASES: &[Case] = &[
    Case {
        name: "thin plate",
        scene: "molds/thin_plate.json",
        boxes: &[[-5.0, 0.0, -2.0, 2.0], [0.0, 40.0, -10.0, 10.0]],
        expected_fill: 0.205,
        symmetric: true,
    },
    Case {
        name: "Z mold",
        scene: "molds/z_mold.json",
        boxes: &[
            [-5.0, 0.0, 33.0, 37.0],
            [0.0, 25.0, 30.0, 40.0],
            [15.0, 25.0, 0.0, 40.0],
            [15.0, 40.0, 0.0, 10.0],
        ],
        expected_fill: 0.180,
        symmetric: false,
    },
];

/// Where the cavity fills last (candidate air traps): the nodes of `fill_time.vtu` that never
/// filled or filled in the last 2 % of the nodes, binned into 2.5 mm squares of the x-y plane;
/// the three squares holding most of them, as (x, y) centre in mm, node count and mean fill
/// time (s, over those that filled).
fn last_filled(fill_time_vtu: &Path) -> anyhow::Result<Vec<([f64; 2], usize, f64)>> {
    use vtkio::model::{Attribute, DataSet, Piece};
    let vtk = vtkio::Vtk::import(fill_time_vtu)?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        anyhow::bail!("{}: not an unstructured grid", fill_time_vtu.display());
    };
    let Some(Piece::Inline(piece)) = pieces.first() else {
        anyhow::bail!("{}: no inline piece", fill_time_vtu.display());
    };
    let pts: Vec<f64> = piece.points.cast_into().unwrap_or_default();
    let Some(Attribute::DataArray(arr)) = piece.data.point.first() else {
        anyhow::bail!("{}: no fill_time array", fill_time_vtu.display());
    };
    let times: Vec<f64> = arr.data.cast_into().unwrap_or_default();
    let mut filled: Vec<f64> = times.iter().copied().filter(|&t| t >= 0.0).collect();
    filled.sort_by(f64::total_cmp);
    let cut = filled
        .get(filled.len().saturating_sub(1 + times.len() / 50))
        .copied()
        .unwrap_or(0.0);
    let mut bins: std::collections::HashMap<[i64; 2], (usize, f64, usize)> = Default::default();
    for (p, &t) in pts.chunks(3).zip(&times) {
        if t < 0.0 || t >= cut {
            let key = [
                (p[0] / 2.5e-3).floor() as i64,
                (p[1] / 2.5e-3).floor() as i64,
            ];
            let e = bins.entry(key).or_default();
            e.0 += 1;
            if t >= 0.0 {
                e.1 += t;
                e.2 += 1;
            }
        }
    }
    let mut v: Vec<([f64; 2], usize, f64)> = bins
        .into_iter()
        .map(|(k, (n, st, nf))| {
            let centre = [(k[0] as f64 + 0.5) * 2.5, (k[1] as f64 + 0.5) * 2.5];
            (centre, n, if nf > 0 { st / nf as f64 } else { -1.0 })
        })
        .collect();
    v.sort_by_key(|e| std::cmp::Reverse(e.1));
    v.truncate(3);
    Ok(v)
}

/// Each case filled at each spacing (0.5 mm, and 0.25 mm with `full`): the report and its
/// bounds.
pub fn run_suite(full: bool) -> anyhow::Result<Outcome> {
    let mut md = String::from("# Filling validation (docs/cases.md, cases 5 and 6)\n\n");
    let _ = writeln!(md, "Provenance: `{}`\n", report::provenance());
    let mut checks = Vec::new();
    let mut results = Vec::new();
    let dxs: &[f64] = if full { &[5e-4, 2.5e-4] } else { &[5e-4] };
    for case in CASES {
        for &dx in dxs {
            let filled = fill(case, dx)?;
            filled.check(&mut checks);
            filled.write_section(&mut md);
            println!("metric filling case={} dx={dx:e} fill_time={:?} fill_fraction={:.5} leaked={} wall_s={:.1}", case.name, filled.fill.fill_time_s, filled.fill.fill_fraction, filled.worst.leaked, filled.summary.wall_time_s);
            results.push(filled.json());
        }
    }
    Outcome::finish("filling", OUT, md, checks, results)
}

/// The worst of each bound's measure over a run's frames.
#[derive(Clone, Copy, Default)]
struct Worst {
    /// The cavity's mass against the released mass, kg.
    mass: f64,
    /// The released mass against rho0 Q t, kg.
    release: f64,
    /// Melt particles outside the cavity by more than dx/2.
    leaked: usize,
    /// The fronts at y = +5 and -5 mm apart along x, m (symmetric cases).
    asym: f64,
}

/// What a frame is measured with: the case, its spacing, a particle's mass (kg), the melt's
/// rest density and the inflow.
#[derive(Clone, Copy)]
struct Measure<'a> {
    case: &'a Case,
    dx: f64,
    m: f64,
    rho0: f64,
    inflow: Inflow,
}

impl Worst {
    /// Takes in the frame of `sim`.
    fn observe(&mut self, sim: &Simulation, w: &Measure) {
        let Measure {
            case,
            dx,
            m,
            rho0,
            inflow,
        } = *w;
        let f = sim.fluid();
        let t = sim.time() as f64;
        let cavity = sim.melt_mass();
        let released = sim.released() as f64 * m;
        self.mass = self.mass.max((cavity - released).abs());
        self.release = self
            .release
            .max((released - rho0 * inflow.volume_by(t as _) as f64).abs());
        self.leaked = self.leaked.max(
            f.pos
                .iter()
                .zip(&f.kind)
                .filter(|(p, &k)| {
                    k == kind::FLUID
                        && !inside(
                            case.boxes,
                            [p.x as f64, p.y as f64, p.z as f64],
                            0.5 * dx * 1e3,
                        )
                })
                .count(),
        );
        if case.symmetric {
            // Front on each side: the furthest x of the melt along y = +-5 mm.
            let front = |side: f64| {
                f.pos
                    .iter()
                    .zip(&f.kind)
                    .filter(|(p, &k)| k == kind::FLUID && (p.y as f64 - side).abs() < dx)
                    .map(|(p, _)| p.x as f64)
                    .fold(f64::NAN, f64::max)
            };
            let (a, b) = (front(5e-3), front(-5e-3));
            if a.is_finite() && b.is_finite() {
                self.asym = self.asym.max((a - b).abs());
            }
        }
    }
}

/// A case filled at one spacing, with what its report needs.
struct Filled<'a> {
    case: &'a Case,
    dx: f64,
    /// The case and its spacing, in words.
    label: String,
    out: PathBuf,
    /// The melt's sound speed, m/s.
    c: Real,
    rho0: f64,
    /// The mass of one layer of the inflow buffer, kg.
    layer: f64,
    summary: Summary,
    fill: FillSummary,
    /// Where the cavity fills last ([`last_filled`]).
    late: Vec<([f64; 2], usize, f64)>,
    /// The melt's mean density at the end over rho0.
    mean_density: f64,
    /// The fill time against V/Q, relative (None for a short shot).
    fill_err: Option<f64>,
    worst: Worst,
}

/// Fills `case` at `dx`, measuring the bounds at every frame.
fn fill(case: &Case, dx: f64) -> anyhow::Result<Filled<'_>> {
    let out = PathBuf::from(OUT).join(format!(
        "{}_{}",
        case.name.replace(' ', "_"),
        (dx * 1e6) as u32
    ));
    let scene = Scene::load(Path::new(case.scene), &[format!("dx={dx:e}")])?;
    let c = scene.material.eos.sound_speed();
    let rho0 = scene.material.rho0 as f64;
    let m = rho0 * dx.powi(3);
    let inflow = scene.process.inflow.expect("filling scenes have an inflow");
    let layer = inflow.area as f64 / (dx * dx) * m;
    let mut worst = Worst::default();
    let opts = RunOptions {
        out_dir: Some(out.clone()),
        progress: Progress::Auto,
        ..Default::default()
    };
    let measure = Measure {
        case,
        dx,
        m,
        rho0,
        inflow,
    };
    let summary = run(scene, &opts, |sim| worst.observe(sim, &measure))?;
    let fill = summary.fill.clone().expect("fill summary");
    let late = last_filled(&out.join("fill_time.vtu"))?;
    // The melt's mean density when the run stopped: mass over the filled volume. The
    // weakly-compressible melt stores this much extra mass before the cavity counts as
    // full, which delays the fill time by about as much.
    let mean_density = fill.injected_mass_kg as f64
        / (rho0 * fill.cavity_volume_m3 as f64 * fill.fill_fraction as f64);
    let fill_err = fill.fill_time_s.map(|t| t / case.expected_fill - 1.0);
    let label = format!("{} at dx = {} mm", case.name, dx * 1e3);
    Ok(Filled {
        case,
        dx,
        label,
        out,
        c,
        rho0,
        layer,
        summary,
        fill,
        late,
        mean_density,
        fill_err,
        worst,
    })
}

impl Filled<'_> {
    /// The fill time, mass, leak and front-symmetry (or whole-fill) bounds.
    fn check(&self, checks: &mut Vec<(String, bool)>) {
        let (case, dx, label, fill, fill_err) =
            (self.case, self.dx, &self.label, &self.fill, self.fill_err);
        let Worst {
            mass: worst_mass,
            release: worst_release,
            leaked,
            asym,
        } = self.worst;
        let (rho0, layer) = (self.rho0, self.layer);
        checks.push((
            format!(
                "{label}: fill time within 5 % of V/Q = {} s ({})",
                case.expected_fill,
                fill.fill_time_s.map_or("short shot".into(), |t| format!(
                    "{t:.4} s, {:+.2} %",
                    100.0 * fill_err.unwrap()
                ))
            ),
            fill_err.is_some_and(|e| e.abs() <= 0.05),
        ));
        checks.push((
            format!("{label}: cavity mass equals the released mass (worst {worst_mass:.2e} kg)"),
            worst_mass <= 1e-9 * rho0 * 1.64e-6,
        ));
        checks.push((
            format!("{label}: released mass within one layer ({layer:.2e} kg) of rho0 Q t (worst {worst_release:.2e} kg)"),
            worst_release <= layer,
        ));
        checks.push((format!("{label}: no fluid particle outside the cavity by more than dx/2 ({leaked} at worst)"), leaked == 0));
        if case.symmetric {
            checks.push((
                format!(
                    "{label}: front positions at y = +-5 mm within 2 dx ({:.3} mm at worst)",
                    asym * 1e3
                ),
                asym <= 2.0 * dx,
            ));
        } else {
            checks.push((
                format!(
                    "{label}: the whole cavity fills (fill fraction {:.4})",
                    fill.fill_fraction
                ),
                !fill.short_shot,
            ));
        }
    }

    /// The case's section of the report.
    fn write_section(&self, md: &mut String) {
        let (case, label, out, fill, fill_err, summary) = (
            self.case,
            &self.label,
            &self.out,
            &self.fill,
            self.fill_err,
            &self.summary,
        );
        let _ = writeln!(
            md,
            "## {label}\n\n- fill time {} (V/Q = {} s), fill fraction {:.4}, short shot {}\n- mean melt density at the end {:.4} rho0 (mass over the filled volume: the compression the gate pressure holds at c = {} m/s)\n- last to fill (candidate air traps; 2.5 mm squares holding the most nodes that filled in the last 2 % or never): {}\n- {} fluid particles at the end, {} steps, wall time {:.0} s, {:.0} ns per particle per step\n- largest unfilled region: {:?} ({:.3} % of the cavity)\n- pictures: `{}/fill_time.svg`, `{}/fill_history.svg`; ParaView: `{}/particles.pvd`, `fill.pvd`\n\n![fill time]({}/fill_time.svg)\n",
            fill.fill_time_s.map_or("none (short shot)".into(), |t| format!("{t:.4} s ({:+.2} %)", 100.0 * fill_err.unwrap())),
            case.expected_fill,
            fill.fill_fraction,
            fill.short_shot,
            self.mean_density,
            self.c,
            self.late.iter()
                .map(|(p, n, t)| format!("({:.1}, {:.1}) mm: {n} nodes, mean fill time {t:.4} s", p[0], p[1]))
                .collect::<Vec<_>>()
                .join("; "),
            summary.particles.fluid,
            summary.steps,
            summary.wall_time_s,
            summary.ns_per_particle_step,
            fill.largest_unfilled_centre,
            100.0 * fill.largest_unfilled_fraction,
            out.display(),
            out.display(),
            out.display(),
            out.file_name().unwrap().to_string_lossy(),
        );
    }

    /// The case's results.
    fn json(&self) -> serde_json::Value {
        let (case, dx, fill, late, summary) =
            (self.case, self.dx, &self.fill, &self.late, &self.summary);
        let mean_density = self.mean_density;
        let Worst {
            mass: worst_mass,
            release: worst_release,
            leaked,
            asym,
        } = self.worst;
        serde_json::json!({
            "case": case.name, "dx": dx, "fill_time_s": fill.fill_time_s, "expected_fill_time_s": case.expected_fill,
            "fill_fraction": fill.fill_fraction, "short_shot": fill.short_shot, "leaked": leaked,
            "mean_density_ratio": mean_density, "last_filled_mm": late.iter().map(|(p, n, t)| serde_json::json!({"centre": p, "nodes": n, "mean_fill_time_s": t})).collect::<Vec<_>>(), "worst_mass_kg": worst_mass, "worst_release_kg": worst_release, "front_asymmetry_m": asym,
            "wall_time_s": summary.wall_time_s, "steps": summary.steps, "ns_per_particle_step": summary.ns_per_particle_step,
        })
    }
}
