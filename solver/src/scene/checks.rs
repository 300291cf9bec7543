//! The rules that span groups: the sound speed of the material against the speeds, forces and
//! lengths of the process and the geometry.

use super::error::Check;
use super::process::Drive;
use super::raw::RawScene;
use super::{Geometry, Material, SceneError};
use crate::math::Real;

/// Delta of Morris et al. (1997): the density variation the sound speed must keep below.
const DELTA: f64 = 0.01;

/// The sound speed is at least ten times the largest speed expected (Mach 0.1), and fast
/// enough for Morris et al.'s viscous and body-force conditions, `c^2 >= nu U / (L delta)`
/// and `c^2 >= F L / delta`, over the flow's smallest length (the thinnest side, or a
/// narrower gate) and the height along the body force.
pub(super) fn sound_speed(
    ck: &Check<'_>,
    raw: &RawScene,
    geometry: &Geometry,
    material: &Material,
    drive: &Drive,
) -> Result<(), SceneError> {
    let c = material.eos.sound_speed();
    let u_ref = drive.u_ref;
    let f = drive.body_force.norm();
    let l_max = geometry.height_along(drive.body_force);
    let u_src = if raw.u_ref.is_some() {
        "u_ref".to_string()
    } else {
        format!("the larger of the inflow speed and the free-fall speed sqrt(2 |F| L) over the height L = {l_max:.3e} m along the body force")
    };
    if c < 10.0 * u_ref {
        return Err(ck.fail(
            "eos.c",
            c,
            format!(
                "too small for Mach 0.1: it must be at least 10 x {u_ref:.3e} m/s ({u_src}); raise \
                 eos.c to {:.3e}, or set u_ref if the flow is slower",
                10.0 * u_ref
            ),
        ));
    }
    let c2 = c * c;
    // The flow's smallest length: the domain's thinnest side, or a narrower gate (a jet's
    // diameter), where the viscous stresses are largest.
    let l_min = geometry
        .shape
        .extents()
        .iter()
        .cloned()
        .fold(Real::INFINITY, Real::min);
    let l_min = geometry
        .gate()
        .map_or(l_min, |g| l_min.min((g.area() as Real).sqrt()));
    let need_visc = material.viscosity.nu_max() * u_ref / (l_min * DELTA as Real);
    let need_force = f * l_max / DELTA as Real;
    if c2 < need_visc || c2 < need_force {
        let need = need_visc.max(need_force).sqrt();
        return Err(ck.fail(
            "eos.c",
            c,
            format!(
                "too small to keep density variations below 1 % (Morris et al. 1997: c^2 >= nu U / \
                 (L delta) and c^2 >= F L / delta); raise eos.c to at least {need:.3e} m/s"
            ),
        ));
    }
    Ok(())
}
