//! When the run ends: at the end time, or once the cavity counts as full, as the fill map
//! measures it.

use super::error::Check;
use super::raw::RawScene;
use super::{Geometry, Inflow, SceneError};
use crate::math::Real;

/// When the run ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeSpec {
    /// End time, s.
    pub t_end: Real,
    /// Whether the run may end before `t_end`, once the cavity is full.
    pub until: Until,
    /// Fill fraction at which the cavity counts as full.
    pub full_fraction: Real,
    /// Time between fill-map updates, s.
    pub fill_interval: Real,
}

/// When the run ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Until {
    /// At `t_end`.
    TEnd,
    /// When the cavity is full (or a short shot is detected), or at `t_end`.
    Filled,
}

/// The end time: checked between the spacing and the shape.
pub(super) fn t_end(ck: &Check<'_>, raw: &RawScene) -> Result<Real, SceneError> {
    ck.positive("t_end", raw.t_end, "the end time (s)")
}

impl TimeSpec {
    /// The end of the run at `t_end`, or once filled through the inflow, with the fill
    /// fraction that counts as full and the fill map's interval (by default 0.5 % of the
    /// expected fill time V/Q, or t_end / 200 without an inflow).
    pub(super) fn from_raw(
        ck: &Check<'_>,
        raw: &RawScene,
        t_end: Real,
        geometry: &Geometry,
        inflow: Option<&Inflow>,
    ) -> Result<Self, SceneError> {
        let until = Until::from(raw.until);
        if until == Until::Filled && inflow.is_none() {
            return Err(ck.fail(
                "until",
                "\"filled\"",
                "filling needs an inflow (the \"inflow\" field)",
            ));
        }
        let full_fraction = raw.fill.full_fraction;
        if !(full_fraction > 0.0 && full_fraction <= 1.0) {
            return Err(ck.fail("fill.full_fraction", full_fraction, "must lie in (0, 1]"));
        }
        let cavity_volume = geometry.shape.volume();
        let fill_interval = match raw.fill.interval {
            Some(iv) => ck.positive("fill.interval", iv, "the fill-map interval (s)")?,
            None => match inflow {
                Some(i) => 0.005 * cavity_volume / (i.speed * i.area),
                None => t_end / 200.0,
            },
        };
        Ok(Self {
            t_end,
            until,
            full_fraction: full_fraction as Real,
            fill_interval,
        })
    }
}
