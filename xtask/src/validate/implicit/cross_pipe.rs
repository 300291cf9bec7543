//! The very viscous pipe with a shear-thinning (Cross) melt against its steady profile.

use super::steps::{implicit, run_case, table, CaseRun, Checks};
use super::viscous_pipe::FORCE;
use super::R;
use sprue::reference::SteadyPipeFlow;
use sprue::Scene;
use std::fmt::Write;
use std::path::Path;

/// Runs molds/poiseuille_viscous_cross.json with the mirrored wall velocity at R/dx = 8, 12,
/// 16, reports it beside the Newtonian pipe's `umax_newtonian` and checks the finest run.
pub(super) fn run(
    umax_newtonian: f64,
    md: &mut String,
    checks: &mut Checks,
) -> anyhow::Result<Vec<CaseRun>> {
    let (force, umax) = (FORCE, umax_newtonian);
    let file = "molds/poiseuille_viscous_cross.json";
    let model = Scene::load(Path::new(file), &[])?.material.viscosity;
    let thinning = SteadyPipeFlow::new(R, &model, force);
    let umax_cross = thinning.centre();
    let cross_ref = |r: f64, _t: f64| thinning.velocity(r);
    let mut cross = Vec::new();
    for res in [8, 12, 16] {
        cross.push(run_case(
            file,
            "Cross, mirrored wall velocity",
            res,
            &implicit("mirror"),
            umax_cross,
            &cross_ref,
        )?);
    }
    let _ = writeln!(
        md,
        "\n## Very viscous shear-thinning pipe ({file}): {model:?}, F = {force} m/s^2, steady \
         u_max = {umax_cross:.4e} m/s ({:.2} times the Newtonian one at nu0)\n",
        umax_cross / umax
    );
    let _ = writeln!(
        md,
        "The viscosity of a step is that of the velocity it starts from, so the steps iterate \
         it to the steady profile; the reference integrates the shear rate that carries \
         tau = rho F r / 2.\n"
    );
    table(md, &cross, model.nu(0.0) as f64);
    if let Some(r) = cross.iter().find(|r| r.res == 16) {
        let last = r.frames.last().map_or(f64::NAN, |f| f.linf);
        checks.push((
            format!(
                "very viscous Cross pipe, R/dx = 16: steady profile L_inf <= 2 % of u_max at the last frame ({:.3} %)",
                100.0 * last
            ),
            last <= 0.02 && r.frames.len() == 5,
        ));
    }
    Ok(cross)
}
