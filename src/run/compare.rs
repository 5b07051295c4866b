//! Comparing a re-run with the states of the original.
//!
//! # Comparison
//!
//! [`StateComparison`] compares recorded and re-simulated `BoomState`
//! messages (of `/boom/state`, or the topic a node under a namespace
//! wrote: [`Divergence::on_topic`] names it) field by field, first bit for
//! bit (`f64::to_bits`), and keeps for each quantity the largest deviation and the largest recorded
//! magnitude (its scale). Against a tolerance `tol`, a floating-point
//! quantity passes when `max |replayed - recorded| <= tol * scale`;
//! `tol = 0` demands bit identity of every field. Every field of the
//! message is compared except `header.frame_id`. The integer fields
//! (`header.stamp`, `step`, `phase`, `rejected_commands`,
//! `clamped_commands`) must always match; the solver diagnostics
//! (`newton_iterations`, `newton_residual`, and `energy_residual`, which is
//! zero to the Newton tolerance) are reported but only fail under bit
//! identity (a changed solver legitimately changes them).
//!
//! The comparison takes one pair of states at a time, in step order, and
//! keeps only the per-field maxima: `replay --check` streams the recorded
//! states into it as the re-simulation reaches them, so its memory does not
//! grow with the length of the recording.

use crate::wire::BoomState;

/// How a field of `boomsim_msgs/msg/BoomState` is read for the comparison.
#[derive(Clone, Copy)]
enum Read {
    /// `header.stamp`: compared as a `Time`, its deviation in ns.
    Stamp,
    /// An integer, compared exactly as an integer.
    Int(fn(&BoomState) -> u64),
    /// A float, compared bit for bit.
    Float(fn(&BoomState) -> f64),
    /// One value per node or per element, compared bit for bit; a
    /// different length is a different model.
    Array(fn(&BoomState) -> &[f64]),
}

use FieldKind::{Diagnostic, Exact, Quantity};

/// Every compared field, in message order: its name, how it is judged and
/// how it is read. Every field of `msg/msg/BoomState.msg` but
/// `header.frame_id` is here (a test checks this against the `.msg`).
/// A row of [`COMPARED`]: the field `$field` of `BoomState`, judged as
/// `$kind`, read as a float, an array or an integer (`as u64::from`: a
/// narrower integer, widened).
macro_rules! float {
    ($kind:ident, $field:ident) => {
        (stringify!($field), $kind, Read::Float(|s| s.$field))
    };
}
macro_rules! array {
    ($kind:ident, $field:ident) => {
        (stringify!($field), $kind, Read::Array(|s| &s.$field))
    };
}
macro_rules! int {
    ($kind:ident, $field:ident) => {
        (stringify!($field), $kind, Read::Int(|s| s.$field))
    };
    ($kind:ident, $field:ident as u64::from) => {
        (
            stringify!($field),
            $kind,
            Read::Int(|s| u64::from(s.$field)),
        )
    };
}

const COMPARED: [(&str, FieldKind, Read); 45] = [
    ("header.stamp", Exact, Read::Stamp),
    int!(Exact, step),
    float!(Quantity, deployed_length),
    float!(Quantity, applied_speed),
    float!(Quantity, commanded_speed),
    int!(Exact, phase as u64::from),
    array!(Quantity, x),
    array!(Quantity, y),
    array!(Quantity, theta),
    array!(Quantity, axial_force),
    array!(Quantity, shear_force),
    array!(Quantity, bending_moment),
    float!(Quantity, kinetic_energy),
    float!(Quantity, strain_energy),
    float!(Quantity, gravitational_energy),
    float!(Quantity, energy_change),
    float!(Quantity, gravity_work),
    float!(Quantity, grid_kinetic_work),
    float!(Quantity, grid_strain_work),
    float!(Quantity, grid_gravity_work),
    float!(Quantity, dissipated_energy),
    float!(Quantity, hub_work),
    // Zero to the Newton tolerance: noise that any solver change moves.
    float!(Diagnostic, energy_residual),
    float!(Quantity, reaction_axial_force),
    float!(Quantity, reaction_transverse_force),
    float!(Quantity, reaction_moment),
    float!(Quantity, hub_angle),
    float!(Quantity, hub_rate),
    float!(Quantity, commanded_hub_rate),
    int!(Diagnostic, newton_iterations as u64::from),
    float!(Diagnostic, newton_residual),
    int!(Exact, rejected_commands),
    int!(Exact, clamped_commands),
    array!(Quantity, z),
    array!(Quantity, qw),
    array!(Quantity, qx),
    array!(Quantity, qy),
    array!(Quantity, qz),
    array!(Quantity, lateral_shear_force),
    array!(Quantity, torsional_moment),
    array!(Quantity, lateral_bending_moment),
    float!(Quantity, reaction_lateral_force),
    float!(Quantity, reaction_torsional_moment),
    float!(Quantity, reaction_lateral_moment),
    float!(Quantity, numerical_dissipation),
];

/// The compared fields of `boomsim_msgs/msg/BoomState`, in message order.
pub const STATE_FIELDS: [&str; COMPARED.len()] = {
    let mut names = [""; COMPARED.len()];
    let mut i = 0;
    while i < COMPARED.len() {
        names[i] = COMPARED[i].0;
        i += 1;
    }
    names
};

/// How a field is judged against a tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// A physical quantity: relative deviation against the tolerance.
    Quantity,
    /// Must match exactly (step, phase, stamps, counters, array lengths).
    Exact,
    /// Solver diagnostics: reported, fail only under bit identity.
    Diagnostic,
}

/// The largest deviation of one field over a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldDeviation {
    pub field: &'static str,
    pub kind: FieldKind,
    /// max |replayed - recorded| (count of differing values for exact fields).
    pub max_abs: f64,
    /// max |recorded| over all compared values.
    pub scale: f64,
    /// Step of the largest deviation.
    pub at_step: u64,
    /// Any bit differed.
    pub bits_differ: bool,
}

impl FieldDeviation {
    /// `max_abs / scale` (or `max_abs` when the scale is 0).
    pub fn relative(&self) -> f64 {
        if self.scale > 0.0 {
            self.max_abs / self.scale
        } else {
            self.max_abs
        }
    }

    /// Whether this field passes at `tolerance` (relative; 0 = bit identity).
    pub fn passes(&self, tolerance: f64) -> bool {
        if !self.bits_differ {
            return true;
        }
        if tolerance == 0.0 {
            return false;
        }
        match self.kind {
            FieldKind::Exact => false,
            FieldKind::Diagnostic => true,
            FieldKind::Quantity => self.max_abs <= tolerance * self.scale,
        }
    }
}

/// Where a re-run first left the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    pub step: u64,
    /// \[s\]
    pub time: f64,
    pub field: &'static str,
    /// Array index (node or element), if the field is an array.
    pub index: Option<usize>,
    pub recorded: String,
    pub replayed: String,
}

impl Divergence {
    /// Says where, naming `topic`, the topic the recorded states were read
    /// from (`/sat1/boom/state` under a namespace: the comparison does not
    /// know it).
    pub fn on_topic(&self, topic: &str) -> String {
        let index = self.index.map(|i| format!("[{i}]")).unwrap_or_default();
        format!(
            "step {} (t = {} s), topic `{topic}`, field `{}{index}`: recorded {}, replayed {}",
            self.step, self.time, self.field, self.recorded, self.replayed
        )
    }
}

/// Accumulates the comparison of recorded and re-simulated states.
#[derive(Debug, Clone)]
pub struct StateComparison {
    tolerance: f64,
    fields: Vec<FieldDeviation>,
    compared: u64,
    first_divergence: Option<Divergence>,
}

impl StateComparison {
    /// `tolerance`: relative, >= 0; 0 demands bit identity.
    pub fn new(tolerance: f64) -> StateComparison {
        let fields = COMPARED
            .iter()
            .map(|&(field, kind, _)| FieldDeviation {
                field,
                kind,
                max_abs: 0.0,
                scale: 0.0,
                at_step: 0,
                bits_differ: false,
            })
            .collect();
        StateComparison {
            tolerance,
            fields,
            compared: 0,
            first_divergence: None,
        }
    }

    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Number of states compared.
    pub fn compared(&self) -> u64 {
        self.compared
    }

    /// Every compared field of every state was bit-identical.
    pub fn bit_identical(&self) -> bool {
        self.fields.iter().all(|f| !f.bits_differ)
    }

    /// Every field passes at the tolerance.
    pub fn passes(&self) -> bool {
        self.fields.iter().all(|f| f.passes(self.tolerance))
    }

    /// The first (step, field) that failed at the tolerance.
    pub fn first_divergence(&self) -> Option<&Divergence> {
        self.first_divergence.as_ref()
    }

    pub fn fields(&self) -> &[FieldDeviation] {
        &self.fields
    }

    /// Compares one state, field by field in message order; returns
    /// whether it passes at the tolerance.
    pub fn compare(&mut self, recorded: &BoomState, replayed: &BoomState) -> bool {
        self.compared += 1;
        let step = recorded.step;
        let time = recorded.header.stamp.to_nanos() as f64 * 1e-9;
        let mut ok = true;
        for (i, &(_, _, read)) in COMPARED.iter().enumerate() {
            match read {
                Read::Stamp => {
                    let (a, b) = (recorded.header.stamp, replayed.header.stamp);
                    let ns = |t: crate::wire::Time| t.to_nanos() as f64;
                    ok &= self.record(i, step, time, None, ns(a), ns(b), a != b);
                }
                Read::Int(get) => {
                    // Compared as integers; the f64 only measures the deviation.
                    let (a, b) = (get(recorded), get(replayed));
                    ok &= self.record(i, step, time, None, a as f64, b as f64, a != b);
                }
                Read::Float(get) => {
                    let (a, b) = (get(recorded), get(replayed));
                    ok &= self.record(i, step, time, None, a, b, a.to_bits() != b.to_bits());
                }
                Read::Array(get) => {
                    let (a, b) = (get(recorded), get(replayed));
                    if a.len() != b.len() {
                        // A different node count is a different model: exact failure.
                        self.fields[i].bits_differ = true;
                        self.fields[i].kind = FieldKind::Exact;
                        self.fields[i].max_abs = f64::INFINITY;
                        self.note(Divergence {
                            step,
                            time,
                            field: self.fields[i].field,
                            index: None,
                            recorded: format!("{} values", a.len()),
                            replayed: format!("{} values", b.len()),
                        });
                        ok = false;
                        continue;
                    }
                    for (k, (&x, &y)) in a.iter().zip(b.iter()).enumerate() {
                        ok &= self.record(i, step, time, Some(k), x, y, x.to_bits() != y.to_bits());
                    }
                }
            }
        }
        ok
    }

    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        i: usize,
        step: u64,
        time: f64,
        index: Option<usize>,
        recorded: f64,
        replayed: f64,
        differs: bool,
    ) -> bool {
        let tolerance = self.tolerance;
        let f = &mut self.fields[i];
        f.scale = f.scale.max(recorded.abs());
        if !differs {
            return true;
        }
        f.bits_differ = true;
        let dev = if recorded.is_nan() || replayed.is_nan() {
            f64::INFINITY
        } else {
            (replayed - recorded).abs()
        };
        if dev > f.max_abs || f.max_abs == 0.0 {
            f.max_abs = dev;
            f.at_step = step;
        }
        // Judge this value on its own against the scale seen so far.
        let fails = match f.kind {
            _ if tolerance == 0.0 => true,
            FieldKind::Exact => true,
            FieldKind::Diagnostic => false,
            FieldKind::Quantity => {
                let within = dev <= tolerance * f.scale;
                !within
            }
        };
        if fails {
            let field = f.field;
            self.note(Divergence {
                step,
                time,
                field,
                index,
                recorded: format!("{recorded:e}"),
                replayed: format!("{replayed:e}"),
            });
        }
        !fails
    }

    fn note(&mut self, d: Divergence) {
        if self.first_divergence.is_none() {
            self.first_divergence = Some(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config;
    use crate::core::Simulation;
    use crate::wire::convert;

    fn sim() -> Simulation {
        let sets = [
            "solver.elements=4",
            "solver.time_step=0.01",
            "deployment.max_acceleration=5.0",
        ]
        .map(String::from);
        Simulation::new(config::load(None, &sets).unwrap().params).unwrap()
    }

    fn state(sim: &Simulation) -> BoomState {
        let mut s = BoomState::default();
        convert::fill_boom_state(&sim.snapshot(), &mut s);
        s
    }

    #[test]
    fn identical_states_compare_bit_identical_and_a_changed_one_names_step_and_field() {
        let mut s = sim();
        s.step().unwrap();
        let rec = state(&s);
        let mut cmp = StateComparison::new(0.0);
        assert!(cmp.compare(&rec, &rec.clone()));
        assert!(cmp.bit_identical() && cmp.passes());
        let mut moved = rec.clone();
        moved.y[2] = f64::from_bits(moved.y[2].to_bits() + 1);
        assert!(!cmp.compare(&rec, &moved));
        let d = cmp.first_divergence().unwrap();
        assert_eq!((d.step, d.field, d.index), (1, "y", Some(2)));
        // One ulp passes a 1e-12 relative tolerance, a phase change never.
        let mut tol = StateComparison::new(1e-12);
        assert!(tol.compare(&rec, &moved));
        assert!(tol.passes() && !tol.bit_identical());
        moved.phase = BoomState::PHASE_RELEASED;
        assert!(!tol.compare(&rec, &moved));
        assert_eq!(tol.first_divergence().unwrap().field, "phase");
    }

    /// The comparison covers the message: every field of
    /// `msg/msg/BoomState.msg` (but `header.frame_id`) is compared, in
    /// message order, so that a field added to the message cannot be left
    /// out of `replay --check`.
    #[test]
    fn every_field_of_the_msg_file_is_compared() {
        let iface = crate::wire::schema::interface("boomsim_msgs/msg/BoomState").unwrap();
        let mut want = Vec::new();
        for f in crate::wire::schema::parse_fields(iface.package, "BoomState", iface.text).unwrap()
        {
            if f.is_constant {
                continue;
            }
            if f.name == "header" {
                want.push("header.stamp".to_string());
            } else {
                want.push(f.name);
            }
        }
        assert_eq!(STATE_FIELDS.to_vec(), want);
    }

    /// A state with every field non-zero and distinct.
    fn varied_state() -> BoomState {
        let mut s = sim();
        s.step().unwrap();
        let mut st = state(&s);
        for (k, v) in [
            &mut st.energy_change,
            &mut st.gravity_work,
            &mut st.grid_kinetic_work,
            &mut st.grid_strain_work,
            &mut st.grid_gravity_work,
            &mut st.dissipated_energy,
            &mut st.energy_residual,
            &mut st.reaction_axial_force,
            &mut st.reaction_transverse_force,
            &mut st.reaction_moment,
        ]
        .into_iter()
        .enumerate()
        {
            *v = 0.25 + k as f64;
        }
        st.clamped_commands = 2;
        st.rejected_commands = 3;
        st
    }

    /// Changing any one field (its first value, for an array) is caught
    /// under bit identity and named as the first divergence. The states
    /// are changed through their JSON form, so that the test does not
    /// hold a second field list.
    #[test]
    fn a_change_in_any_field_is_named_as_the_divergence() {
        let rec = varied_state();
        let json = serde_json::to_value(&rec).unwrap();
        for field in STATE_FIELDS {
            let mut moved = json.clone();
            let slot = match field.split_once('.') {
                Some((a, b)) => &mut moved[a][b]["nanosec"],
                None => &mut moved[field],
            };
            let slot = match slot {
                serde_json::Value::Array(items) => &mut items[0],
                other => other,
            };
            *slot = if let Some(i) = slot.as_u64() {
                serde_json::json!(i + 1)
            } else {
                serde_json::json!(slot.as_f64().unwrap() * 1.5 + 1.0)
            };
            let moved: BoomState = serde_json::from_value(moved).unwrap();
            let mut cmp = StateComparison::new(0.0);
            assert!(!cmp.compare(&rec, &moved), "{field}");
            assert_eq!(cmp.first_divergence().unwrap().field, field);
            let differing: Vec<_> = cmp
                .fields()
                .iter()
                .filter(|f| f.bits_differ)
                .map(|f| f.field)
                .collect();
            assert_eq!(differing, [field]);
        }
    }

    /// A regression test for the guide reaction: a relative change of 1e-6
    /// in `reaction_moment` fails bit identity and a 1e-9 tolerance, and
    /// passes 1e-3, with the deviation reported on that field.
    #[test]
    fn a_changed_reaction_moment_is_detected() {
        let rec = varied_state();
        let mut moved = rec.clone();
        moved.reaction_moment *= 1.0 + 1e-6;
        let mut exact = StateComparison::new(0.0);
        assert!(!exact.compare(&rec, &moved));
        let d = exact.first_divergence().unwrap();
        assert_eq!((d.field, d.index), ("reaction_moment", None));
        let mut tight = StateComparison::new(1e-9);
        assert!(!tight.compare(&rec, &moved) && !tight.passes());
        let mut loose = StateComparison::new(1e-3);
        assert!(loose.compare(&rec, &moved) && loose.passes());
        let f = loose
            .fields()
            .iter()
            .find(|f| f.field == "reaction_moment")
            .unwrap();
        assert!(
            f.bits_differ && (f.relative() - 1e-6).abs() < 1e-12,
            "{f:?}"
        );
    }
}
