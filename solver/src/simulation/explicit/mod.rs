//! The explicit step: weakly compressible SPH with the kick-drift-kick leapfrog (Xu et al.
//! 2013; docs/method.md, section 17). Its plan ([`plan`]) lists the passes a scene runs, its
//! stages ([`stages`]) what each does to the arrays.

pub(crate) mod plan;
mod stages;

use super::core::{wrapped, Core};
use super::scheme::Scheme;
use crate::columns::{particle_columns, Columns};
use crate::error::SolverError;
use crate::math::{Mat3, Real, Vec3};
use crate::neighbors::Wrap;
use crate::passes;
use crate::scene::{ExplicitOptions, Scene};
use crate::timestep::{stable_dt, Limit, TimeStepFactors};
use plan::{Features, Pass, Plan};
use std::time::{Duration, Instant};

particle_columns! {
    /// The explicit step's own per-particle fields.
    pub(crate) struct ExplicitFields {
        /// Density rate of the committed state, kg/m^3/s.
        pub drho: Real => Carried,
        /// Acceleration of the new state, m/s^2.
        pub acc_new: Vec3 => Scratch,
        /// Density rate of the new state, kg/m^3/s.
        pub drho_new: Real => Scratch,
        /// Extra stress (the stress form, or the full-stress artificial stress), Pa.
        pub tau: Mat3 => Scratch,
        /// Artificial stress.
        pub art: Mat3 => Scratch,
        /// XSPH velocity correction for the next drift, m/s.
        pub xsph: Vec3 => Carried,
    }
}

/// The explicit scheme: its plan, its fields and what sets its time step.
pub(crate) struct Explicit {
    plan: Plan,
    fields: ExplicitFields,
    /// The extra stress at the walls (the stress form only), one per boundary particle.
    wall_tau: Vec<Mat3>,
    /// The inflow pressure pass's output, swapped with the pressure.
    p_out: Vec<Real>,
    times: Vec<Duration>,
    time_step: TimeStepFactors,
    /// The sound speed, m/s.
    c: Real,
    /// The fastest viscous decay rate's coefficient: `nu_max` times the viscous form's factor.
    nu_decay: Real,
    /// The scene and its explicit options, for a plan made again without its savings.
    scene: Scene,
    options: ExplicitOptions,
}

impl Explicit {
    /// The scheme of `scene` for `n` fluid and `nb` boundary particles.
    pub fn new(
        scene: &Scene,
        options: &ExplicitOptions,
        features: Features,
        n: usize,
        nb: usize,
    ) -> Self {
        let plan = Plan::new(scene, options, features);
        let mut fields = ExplicitFields::default();
        fields.fit(n, &Self::on(features));
        let method = &scene.method;
        Self {
            times: vec![Duration::ZERO; plan.passes().len()],
            plan,
            fields,
            wall_tau: vec![Mat3::zeros(); if features.stress { nb } else { 0 }],
            p_out: Vec::new(),
            time_step: method.time_step,
            c: scene.material.eos.sound_speed(),
            nu_decay: scene.material.viscosity.nu_max() * method.viscous_form.fastest_decay(),
            scene: scene.clone(),
            options: *options,
        }
    }

    /// Which of its columns a scene with `features` uses.
    fn on(features: Features) -> impl Fn(&str) -> bool {
        move |name| match name {
            "tau" => features.extra_stress,
            "art" => features.artificial_stress,
            "xsph" => features.xsph,
            _ => true,
        }
    }

    fn run_pass<W: Wrap>(
        &mut self,
        c: &mut Core,
        pass: Pass,
        wrap: W,
        dt: Real,
    ) -> Result<(), SolverError> {
        match pass {
            Pass::Drift => self.drift(c, dt),
            Pass::Sort => c.sort(&mut self.fields),
            Pass::Predict => self.predict(c, dt),
            Pass::Eos { constant_nu } => self.equation_of_state(c, constant_nu),
            Pass::InflowPressure => self.inflow_pressure(c, wrap),
            Pass::WallPressure => c.wall_state(wrap),
            Pass::VelocityGradient => c.velocity_gradient(wrap, &mut self.fields.tau),
            Pass::ArtificialStress(a) => {
                let (f, own) = (&c.fields, &mut self.fields);
                passes::artificial_stress::compute(&a, &f.p, &own.tau, &f.rho_pred, &mut own.art);
            }
            Pass::WallStress => self.wall_stress(c, wrap),
            Pass::Momentum(variant) => self.momentum(c, wrap, variant),
            Pass::Xsph(eps) => self.xsph(c, wrap, eps),
            Pass::InflowMotion => self.prescribe_inflow(c, c.time + dt),
            Pass::Kick => self.kick(c, dt)?,
            Pass::DensityReinit { every } => {
                if c.steps.is_multiple_of(every) {
                    self.reinit_density(c, wrap);
                }
            }
            Pass::Shifting(_) => c.shift(wrap, dt),
            Pass::InflowRelease => c.release_inflow(&mut self.fields),
            Pass::TimeStep => (c.dt, c.limit) = self.next_dt(c),
        }
        Ok(())
    }

    /// The passes at `indices`, each timed.
    fn run<W: Wrap>(
        &mut self,
        c: &mut Core,
        indices: std::ops::Range<usize>,
        wrap: W,
        dt: Real,
    ) -> Result<(), SolverError> {
        for i in indices {
            let clock = Instant::now();
            self.run_pass(c, self.plan.pass(i), wrap, dt)?;
            self.times[i] += clock.elapsed();
        }
        Ok(())
    }
}

impl Scheme for Explicit {
    fn name(&self) -> &'static str {
        "explicit"
    }

    fn pass_names(&self) -> Vec<&'static str> {
        self.plan.passes().iter().map(|p| p.name()).collect()
    }

    fn pass_times(&self) -> &[Duration] {
        &self.times
    }

    fn describe(&self) -> Vec<(&'static str, String)> {
        let s = &self.scene;
        let u = s.process.u_ref;
        vec![(
            "c",
            format!(
                "{:.4e} m/s (u_ref {u:.3e} m/s, Mach {:.3})",
                self.c,
                u / self.c
            ),
        )]
    }

    /// The rate evaluation alone, at the initial state (the inflow motion at t = 0), then the
    /// rates taken as those of the committed state.
    fn start(&mut self, c: &mut Core) -> Result<(), SolverError> {
        c.fields.vel_pred.copy_from_slice(&c.fluid.vel);
        c.fields.rho_pred.copy_from_slice(&c.fluid.rho);
        let rates = self.plan.rates();
        wrapped!(c.wrap, w => {
            for i in rates.clone() {
                self.run_pass(c, self.plan.pass(i), w, 0.0)?;
            }
        });
        std::mem::swap(&mut c.fields.acc, &mut self.fields.acc_new);
        std::mem::swap(&mut self.fields.drho, &mut self.fields.drho_new);
        Ok(())
    }

    fn step(&mut self, c: &mut Core, dt: Real) -> Result<(), SolverError> {
        let all = 0..self.plan.passes().len();
        wrapped!(c.wrap, w => self.run(c, all, w, dt))
    }

    fn next_dt(&self, c: &Core) -> (Real, Limit) {
        stable_dt(
            &self.time_step,
            c.kernel.h(),
            self.c,
            c.stats.v_max,
            self.nu_decay,
            c.stats.a_max,
        )
    }

    fn columns(&mut self) -> &mut dyn Columns {
        &mut self.fields
    }

    fn fit(&mut self, n: usize) {
        self.fields.fit(n, &Self::on(self.plan.features));
    }

    fn keeps_shear_rate(&self) -> bool {
        self.plan.features.shear_in_step
    }

    fn carries_pressure(&self) -> bool {
        false
    }

    fn carry(&self) -> Vec<u8> {
        let mut fields = self.fields.clone();
        fields.drop_scratch();
        postcard::to_stdvec(&(fields, &self.wall_tau)).unwrap_or_default()
    }

    fn restore(&mut self, bytes: &[u8], n: usize) -> Result<(), String> {
        let (fields, wall_tau): (ExplicitFields, Vec<Mat3>) =
            postcard::from_bytes(bytes).map_err(|e| format!("the explicit step's state: {e}"))?;
        self.fields = fields;
        self.fit(n);
        if wall_tau.len() == self.wall_tau.len() {
            self.wall_tau = wall_tau;
        }
        Ok(())
    }

    fn bytes(&self) -> usize {
        use crate::columns::bytes as b;
        self.fields.bytes() + b(&self.wall_tau) + b(&self.p_out)
    }

    fn without_savings(&mut self, c: &mut Core, shear: bool, far_boundary: bool) {
        let mut features = self.plan.features;
        if shear && !features.shear_in_step {
            features.shear_in_step = true;
        }
        if far_boundary {
            features.skip_far_boundary = false;
            c.params.skip_far_boundary = false;
            c.walls.fluid_near.clear();
        }
        self.plan = Plan::new(&self.scene, &self.options, features);
        self.times = vec![Duration::ZERO; self.plan.passes().len()];
    }
}
