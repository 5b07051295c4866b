//! Parameters of a deployment run, in SI units.
//!
//! These structs are the public contract of the configuration files in
//! `config/`: every field is a dotted TOML key (`beam.axial_stiffness`, ...).
//! Unknown keys are refused (`deny_unknown_fields`) and [`Params::validate`]
//! names the key and the accepted range of any value that is out of range.

use serde::{Deserialize, Serialize};

/// Everything the solver needs to run one deployment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub beam: BeamParams,
    pub deployment: DeploymentParams,
    #[serde(default)]
    pub environment: EnvironmentParams,
    pub solver: SolverParams,
    /// The base the guide is mounted on; absent means a fixed base (the
    /// paper's setting), and a fixed base is not written back out, so that
    /// stored configurations of fixed-base runs are unchanged.
    #[serde(default, skip_serializing_if = "BaseParams::is_fixed")]
    pub base: BaseParams,
    /// A rigid body carried by the tip node (`[tip]`); absent means none,
    /// and an absent table is not written back out, so that stored
    /// configurations of runs without one are unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<TipParams>,
}

/// A rigid body fixed to the tip node, its centre of mass on the node (a
/// payload: a magnetometer, an antenna feed, a sail corner). It moves with
/// the tip node, the one material point of the moving grid that never
/// streams through it (`core::grid`), through deployment, retraction and
/// release: its mass and rotary inertia are lumped on the tip node's rows
/// of `M1`, its weight on the tip node's load (`core::dynamics`, "The tip
/// body").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TipParams {
    /// m, the body's mass \[kg\], >= 0.
    pub mass: f64,
    /// `[Jx, Jy, Jz]`, the body's moments of inertia about the section
    /// axes at the tip through the tip node [kg m^2] (x along the beam, z
    /// normal to the plane of motion). The planar model turns about z
    /// only: it uses `Jz` and refuses nonzero `Jx`, `Jy`. Default: a point
    /// mass, `[0, 0, 0]`.
    #[serde(default)]
    pub inertia: [f64; 3],
}

impl TipParams {
    /// The body's inertia on the planar nodal fields `(x, y, theta)`:
    /// `(m, m, Jz)`.
    pub fn planar_inertia(&self) -> [f64; 3] {
        [self.mass, self.mass, self.inertia[2]]
    }

    fn validate(&self, transport: crate::core::grid::TransportModel) -> Result<(), ParamError> {
        require(
            self.mass.is_finite() && self.mass >= 0.0,
            "tip.mass",
            self.mass,
            || "a finite number >= 0 (kilograms)".into(),
        )?;
        let [jx, jy, jz] = self.inertia;
        if jx != 0.0 || jy != 0.0 || !(jz.is_finite() && jz >= 0.0) {
            return Err(ParamError {
                key: "tip.inertia",
                value: format!("{:?}", self.inertia),
                accepted: "[0.0, 0.0, Jz] with Jz a finite number >= 0 (kg m^2): the planar \
                           model turns about z only, so Jx and Jy must be 0"
                    .into(),
            });
        }
        require(
            transport == crate::core::grid::TransportModel::RelativeToGrid,
            "tip.mass",
            self.mass,
            || {
                "a [tip] table only with solver.transport = \"relative_to_grid\" (with \
                 \"paper_literal\" the tip node is not a material point)"
                    .into()
            },
        )
    }
}

/// Cross-section properties of the (uniform) boom.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamParams {
    /// EA, axial stiffness \[N\].
    pub axial_stiffness: f64,
    /// GA, shear stiffness (shear correction included) \[N\].
    pub shear_stiffness: f64,
    /// EI, bending stiffness [N m^2].
    pub bending_stiffness: f64,
    /// rhoA, mass per unit reference length [kg/m].
    pub mass_per_length: f64,
    /// rhoI, rotary inertia of the cross section per unit length [kg m].
    pub rotary_inertia_per_length: f64,
    /// eta, the Kelvin-Voigt damping time of the section strains \[s\]: the
    /// section stresses gain `eta C dGamma/dt`, which damps a mode of
    /// angular frequency omega at the ratio `zeta = eta omega / 2`.
    /// 0 (the default) is the undamped beam of the paper.
    #[serde(default)]
    pub damping_time: f64,
}

/// What happens when the deployed length reaches `max_length`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AtFullLength {
    /// The root clamp is removed and the beam flies (or falls) freely:
    /// the paper's example 1.
    Release,
    /// The beam stays clamped at the guide exit: the paper's example 2.
    Hold,
}

/// The deployment mechanism: lengths and speed limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeploymentParams {
    /// L0, deployed length at t = 0 \[m\]. Must be > 0 (the paper's Eq. 40
    /// would give zero-length elements at t = 0).
    pub initial_length: f64,
    /// Shortest length retraction may reach \[m\].
    pub min_length: f64,
    /// Full length \[m\].
    pub max_length: f64,
    /// Commanded deployment speed at t = 0 [m/s]; positive deploys,
    /// negative retracts. The applied speed at t = 0 is this value limited
    /// by `max_speed`: the beam starts undeformed and moving with the
    /// phantom beam, as in the paper's examples.
    pub speed: f64,
    /// Largest applied speed magnitude [m/s].
    pub max_speed: f64,
    /// Largest applied acceleration magnitude [m/s^2].
    pub max_acceleration: f64,
    /// `"release"` or `"hold"`.
    pub at_full_length: AtFullLength,
}

/// Uniform body forces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentParams {
    /// Gravitational acceleration in the plane of motion [m/s^2]; x is the
    /// deployment direction, y is "up".
    pub gravity: [f64; 2],
}

impl Default for EnvironmentParams {
    fn default() -> Self {
        Self {
            gravity: [0.0, -9.80665],
        }
    }
}

/// How the hub carrying the guide moves (`base.mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseMode {
    /// The guide is fixed in inertial space (the paper's setting).
    #[default]
    Fixed,
    /// The hub's angular rate follows a command (`base.initial_rate`, then
    /// rate commands, or the `base.spin_up` manoeuvre) through
    /// `base.max_rate` and `base.max_angular_acceleration`.
    Prescribed,
    /// The hub has the inertia `base.hub_inertia` and no torque acts on it
    /// but the beam's: it starts at `base.initial_rate` and turns as the
    /// beam lets it (deployment spins it down).
    Free,
}

/// The planar spin-up manoeuvre of Kane, Ryan & Banerjee (JGCD 1987) and
/// Simo & Vu-Quoc (J. Appl. Mech. 1986): the hub angle
/// `psi(t) = (W/T) (t^2/2 + (T/2 pi)^2 (cos(2 pi t/T) - 1))` for `t < T`,
/// the constant rate `W` after.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpinUp {
    /// W, the final rate [rad/s].
    pub rate: f64,
    /// T, the duration of the manoeuvre \[s\].
    pub time: f64,
}

/// A rigid hub rotating about the z axis (normal to the plane of motion)
/// through the origin, with the guide exit on its rim pointing radially
/// outward: at hub angle `psi` the exit is at `r (cos psi, sin psi)` and the
/// guide points along `(cos psi, sin psi)`. At `psi = 0` this is the fixed
/// guide of the paper moved out by `r` along x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseParams {
    /// `"fixed"` (default), `"prescribed"` or `"free"`.
    #[serde(default)]
    pub mode: BaseMode,
    /// r, the radius of the hub: distance from the rotation axis to the
    /// guide exit \[m\].
    #[serde(default)]
    pub hub_radius: f64,
    /// The commanded hub rate at t = 0 [rad/s], counter-clockwise positive;
    /// the beam starts turning rigidly with the hub at this rate.
    #[serde(default)]
    pub initial_rate: f64,
    /// Largest commanded rate magnitude [rad/s]; commands beyond it are
    /// clamped and counted.
    #[serde(default = "default_max_rate")]
    pub max_rate: f64,
    /// Largest applied angular acceleration magnitude [rad/s^2].
    #[serde(default = "default_max_angular_acceleration")]
    pub max_angular_acceleration: f64,
    /// A spin-up manoeuvre from rest at t = 0 in place of the commands
    /// (`initial_rate` must then be 0); rate commands take over after it.
    #[serde(default)]
    pub spin_up: Option<SpinUp>,
    /// J, the hub's moment of inertia about its axis [kg m^2]
    /// (`mode = "free"` only). The stowed boom is taken to sit on the axis:
    /// it adds nothing to J.
    #[serde(default)]
    pub hub_inertia: f64,
}

fn default_max_rate() -> f64 {
    10.0
}

fn default_max_angular_acceleration() -> f64 {
    1.0
}

impl Default for BaseParams {
    fn default() -> Self {
        Self {
            mode: BaseMode::Fixed,
            hub_radius: 0.0,
            initial_rate: 0.0,
            max_rate: default_max_rate(),
            max_angular_acceleration: default_max_angular_acceleration(),
            spin_up: None,
            hub_inertia: 0.0,
        }
    }
}

impl BaseParams {
    /// The default fixed base (nothing to write out).
    pub fn is_fixed(&self) -> bool {
        *self == Self::default()
    }

    /// Checks the base's values against each other; the first offending
    /// key is named (both models' rule).
    pub(crate) fn validate(&self) -> Result<(), ParamError> {
        let radius = self.hub_radius;
        require(
            radius.is_finite() && radius >= 0.0,
            "base.hub_radius",
            radius,
            || "a finite number >= 0 (metres)".into(),
        )?;
        positive("base.max_rate", self.max_rate)?;
        positive(
            "base.max_angular_acceleration",
            self.max_angular_acceleration,
        )?;
        let rate = self.initial_rate;
        require(
            rate.is_finite() && rate.abs() <= self.max_rate,
            "base.initial_rate",
            rate,
            || {
                format!(
                    "a finite rate with |initial_rate| <= base.max_rate ({} rad/s)",
                    self.max_rate
                )
            },
        )?;
        if self.mode == BaseMode::Fixed && !self.is_fixed() {
            let key = if self.hub_radius != 0.0 {
                "base.hub_radius"
            } else if self.initial_rate != 0.0 {
                "base.initial_rate"
            } else if self.spin_up.is_some() {
                "base.spin_up"
            } else if self.hub_inertia != 0.0 {
                "base.hub_inertia"
            } else if self.max_rate != default_max_rate() {
                "base.max_rate"
            } else {
                "base.max_angular_acceleration"
            };
            return Err(ParamError {
                key,
                value: "set".into(),
                accepted: "only with base.mode = \"prescribed\" or \"free\" (a fixed \
                           base has no hub to turn)"
                    .into(),
            });
        }
        match self.mode {
            BaseMode::Free => {
                positive("base.hub_inertia", self.hub_inertia).map_err(|e| ParamError {
                    accepted: "a finite number > 0 (kg m^2) for base.mode = \"free\"".into(),
                    ..e
                })?;
                if self.spin_up.is_some() {
                    return Err(ParamError {
                        key: "base.spin_up",
                        value: "set".into(),
                        accepted: "only with base.mode = \"prescribed\" (a free hub turns \
                                   as the beam lets it)"
                            .into(),
                    });
                }
            }
            _ => require(
                self.hub_inertia == 0.0,
                "base.hub_inertia",
                self.hub_inertia,
                || "only with base.mode = \"free\"".into(),
            )?,
        }
        if let Some(spin) = self.spin_up {
            require(
                spin.rate.is_finite() && spin.rate.abs() <= self.max_rate,
                "base.spin_up.rate",
                spin.rate,
                || {
                    format!(
                        "a finite rate with |rate| <= base.max_rate ({} rad/s)",
                        self.max_rate
                    )
                },
            )?;
            positive("base.spin_up.time", spin.time)?;
            require(self.initial_rate == 0.0, "base.initial_rate", rate, || {
                "0 when base.spin_up is given (the manoeuvre starts from rest)".into()
            })?;
        }
        Ok(())
    }
}

/// Discretization and Newton-Raphson settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverParams {
    /// Number of (variable-length) finite elements.
    pub elements: usize,
    /// Time step h \[s\].
    pub time_step: f64,
    /// Simulated time of an offline run \[s\].
    pub duration: f64,
    /// Relative tolerance on the Newton residual and increment.
    #[serde(default = "default_newton_tolerance")]
    pub newton_tolerance: f64,
    /// Newton iterations allowed before the step is cut.
    #[serde(default = "default_max_newton_iterations")]
    pub max_newton_iterations: u32,
    /// Largest energy-balance residual a step may leave, relative to the
    /// energy scale of the run (see `core::dynamics`): a step beyond it is
    /// cut and retried, and refused at the smallest sub-step.
    #[serde(default = "default_energy_tolerance")]
    pub energy_tolerance: f64,
    /// Smallest sub-step the step-size control may cut down to \[s\].
    /// Default: `time_step / 1024`.
    #[serde(default)]
    pub min_time_step: Option<f64>,
    /// Transport velocity of the kinetic terms: `"relative_to_grid"` (the
    /// default, see `core::grid`) or `"paper_literal"` (a verification aid
    /// only).
    #[serde(default)]
    pub transport: crate::core::grid::TransportModel,
    /// Numerical dissipation of the modes the step does not resolve, in
    /// [0, 1] (dimensionless): 0 (the default) is the energy-conserving
    /// scheme exactly, 1 the most dissipative. A mode of angular frequency
    /// omega keeps `|lambda|^2 = (1 + (1-theta)^2 (omega h)^2) / (1 +
    /// theta^2 (omega h)^2)`, `theta = (1 + chi)/2`, of its energy per step
    /// (`core::dynamics`, "High-frequency dissipation"). Fixed base only.
    /// Written out only when nonzero, so that the configuration a
    /// conserving run records is what it was before the key existed.
    #[serde(default, skip_serializing_if = "is_conserving")]
    pub high_frequency_dissipation: f64,
}

fn is_conserving(chi: &f64) -> bool {
    *chi == 0.0
}

fn default_newton_tolerance() -> f64 {
    1e-10
}

fn default_energy_tolerance() -> f64 {
    1e-7
}

fn default_max_newton_iterations() -> u32 {
    25
}

/// The most steps an offline run (`solver.duration / solver.time_step`)
/// may take: a day of simulated time at a millisecond step is 8.64e7; a run
/// beyond 1e8 steps (`solver.time_step = 1e-12`, `solver.duration = 1e9`)
/// would not finish in any useful time and is refused with both keys
/// named.
pub const MAX_OFFLINE_STEPS: u64 = 100_000_000;

impl SolverParams {
    pub fn min_time_step(&self) -> f64 {
        self.min_time_step.unwrap_or(self.time_step / 1024.0)
    }

    /// The number of steps of an offline run, `duration / time_step`
    /// rounded: at least one (a `time_step` beyond the `duration` ran no
    /// step and reported success) and at most [`MAX_OFFLINE_STEPS`].
    pub fn offline_steps(&self) -> Result<u64, ParamError> {
        let steps = (self.duration / self.time_step).round();
        if steps.is_nan() || steps < 1.0 {
            return Err(ParamError {
                key: "solver.duration",
                value: format!("{:?}", self.duration),
                accepted: format!(
                    "at least one solver.time_step ({:?} s) for an offline run",
                    self.time_step
                ),
            });
        }
        if steps > MAX_OFFLINE_STEPS as f64 {
            return Err(ParamError {
                key: "solver.duration",
                value: format!("{:?}", self.duration),
                accepted: format!(
                    "at most MAX_OFFLINE_STEPS = {MAX_OFFLINE_STEPS} steps of solver.time_step \
                     ({:?} s) for an offline run, i.e. solver.duration <= {:e} s, or a longer \
                     solver.time_step; {steps:e} steps were asked",
                    self.time_step,
                    MAX_OFFLINE_STEPS as f64 * self.time_step
                ),
            });
        }
        Ok(steps as u64)
    }
}

/// A parameter outside its accepted range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}` = {value} is not accepted: {accepted}")]
pub struct ParamError {
    /// Dotted key of the offending parameter, e.g. `beam.axial_stiffness`.
    pub key: &'static str,
    /// The value found, formatted.
    pub value: String,
    /// What would be accepted.
    pub accepted: String,
}

/// `Ok` if `holds`, else the error naming `key`, its value `value` and
/// what would be accepted.
fn require(
    holds: bool,
    key: &'static str,
    value: f64,
    accepted: impl FnOnce() -> String,
) -> Result<(), ParamError> {
    if holds {
        Ok(())
    } else {
        Err(ParamError {
            key,
            value: format!("{value:?}"),
            accepted: accepted(),
        })
    }
}

fn positive(key: &'static str, v: f64) -> Result<(), ParamError> {
    require(v.is_finite() && v > 0.0, key, v, || {
        "a finite number > 0".into()
    })
}

fn finite(key: &'static str, v: f64) -> Result<(), ParamError> {
    require(v.is_finite(), key, v, || "a finite number".into())
}

/// A number in the open interval (0, 1).
fn fraction(key: &'static str, v: f64) -> Result<(), ParamError> {
    require(v.is_finite() && v > 0.0 && v < 1.0, key, v, || {
        "a number in (0, 1)".into()
    })
}

impl BeamParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("beam.axial_stiffness", self.axial_stiffness)?;
        positive("beam.shear_stiffness", self.shear_stiffness)?;
        positive("beam.bending_stiffness", self.bending_stiffness)?;
        positive("beam.mass_per_length", self.mass_per_length)?;
        positive(
            "beam.rotary_inertia_per_length",
            self.rotary_inertia_per_length,
        )?;
        let eta = self.damping_time;
        require(
            eta.is_finite() && eta >= 0.0,
            "beam.damping_time",
            eta,
            || "a finite number >= 0 (seconds; 0 = undamped)".into(),
        )
    }
}

impl DeploymentParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("deployment.min_length", self.min_length)?;
        positive("deployment.initial_length", self.initial_length)?;
        positive("deployment.max_length", self.max_length)?;
        require(
            self.min_length <= self.initial_length,
            "deployment.min_length",
            self.min_length,
            || {
                format!(
                    "0 < min_length <= deployment.initial_length ({})",
                    self.initial_length
                )
            },
        )?;
        require(
            self.initial_length < self.max_length,
            "deployment.initial_length",
            self.initial_length,
            || {
                format!(
                    "min_length <= initial_length < deployment.max_length ({})",
                    self.max_length
                )
            },
        )?;
        finite("deployment.speed", self.speed)?;
        positive("deployment.max_speed", self.max_speed)?;
        positive("deployment.max_acceleration", self.max_acceleration)
    }
}

impl SolverParams {
    /// Checks the solver's values.
    fn validate(&self) -> Result<(), ParamError> {
        if self.elements == 0 || self.elements > 1_000_000 {
            return Err(ParamError {
                key: "solver.elements",
                value: format!("{:?}", self.elements),
                accepted: "an integer from 1 to 1000000".into(),
            });
        }
        positive("solver.time_step", self.time_step)?;
        let duration = self.duration;
        require(
            duration.is_finite() && duration >= 0.0,
            "solver.duration",
            duration,
            || "a finite number >= 0".into(),
        )?;
        fraction("solver.newton_tolerance", self.newton_tolerance)?;
        fraction("solver.energy_tolerance", self.energy_tolerance)?;
        if self.max_newton_iterations == 0 {
            return Err(ParamError {
                key: "solver.max_newton_iterations",
                value: "0".into(),
                accepted: "an integer >= 1".into(),
            });
        }
        let chi = self.high_frequency_dissipation;
        require(
            (0.0..=1.0).contains(&chi),
            "solver.high_frequency_dissipation",
            chi,
            || "a number in [0, 1] (0 = the energy-conserving scheme)".into(),
        )?;
        if let Some(m) = self.min_time_step {
            require(
                m.is_finite() && m > 0.0 && m <= self.time_step,
                "solver.min_time_step",
                m,
                || format!("0 < min_time_step <= solver.time_step ({})", self.time_step),
            )?;
        }
        Ok(())
    }
}

impl Params {
    /// These parameters with the drive's limits `deployment.max_speed`
    /// [m/s] and `deployment.max_acceleration` [m/s^2] changed where given
    /// (not validated: the model that takes them does).
    pub fn with_drive_limits(
        &self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
    ) -> Params {
        let mut params = self.clone();
        if let Some(v) = max_speed {
            params.deployment.max_speed = v;
        }
        if let Some(a) = max_acceleration {
            params.deployment.max_acceleration = a;
        }
        params
    }

    /// These parameters with the drive's limits changed where given
    /// ([`Self::with_drive_limits`]) if `validate`, the validation of the
    /// model that takes them, passes them; its refusal otherwise.
    pub(crate) fn with_valid_drive_limits(
        &self,
        max_speed: Option<f64>,
        max_acceleration: Option<f64>,
        validate: impl FnOnce(&Params) -> Result<(), ParamError>,
    ) -> Result<Params, ParamError> {
        let params = self.with_drive_limits(max_speed, max_acceleration);
        validate(&params)?;
        Ok(params)
    }

    /// Checks every value against its accepted range; the first offending
    /// key is reported.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.beam.validate()?;
        self.deployment.validate()?;
        self.base.validate()?;
        if let Some(tip) = &self.tip {
            tip.validate(self.solver.transport)?;
        }
        finite("environment.gravity[0]", self.environment.gravity[0])?;
        finite("environment.gravity[1]", self.environment.gravity[1])?;
        self.solver.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solver(time_step: f64, duration: f64) -> SolverParams {
        SolverParams {
            elements: 4,
            time_step,
            duration,
            newton_tolerance: 1e-10,
            max_newton_iterations: 25,
            energy_tolerance: 1e-7,
            min_time_step: None,
            transport: Default::default(),
            high_frequency_dissipation: 0.0,
        }
    }

    /// Hardening (issue 12): a run that cannot finish, or that would run no
    /// step at all, is refused with both keys named.
    #[test]
    fn offline_runs_that_cannot_finish_or_run_nothing_are_refused() {
        assert_eq!(solver(1e-3, 2.0).offline_steps(), Ok(2000));
        for (h, duration) in [(1e-12, 32.0), (5e-324, 1.0), (1e-3, 1e9)] {
            let e = solver(h, duration).offline_steps().unwrap_err();
            let text = e.to_string();
            assert!(
                text.contains("solver.duration") && text.contains("solver.time_step"),
                "{text}"
            );
            assert!(text.contains("MAX_OFFLINE_STEPS"), "{text}");
        }
        let e = solver(1.0, 0.2).offline_steps().unwrap_err().to_string();
        assert!(e.contains("at least one solver.time_step"), "{e}");
    }
}
