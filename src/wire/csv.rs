//! The CSV form of a state: one row per step (`simulate --csv`, `replay
//! --csv`), its columns named in [`CSV_HEADER`].
//!
//! Scripts read the columns by name, so columns are only ever appended:
//! the first ten are the original ones; the energy balance, the guide's
//! reaction and a turning hub followed; then the tip's position out of
//! the plane and its section quaternion (`tip_z` \[m\], `tip_qw, tip_qx,
//! tip_qy, tip_qz`: the planar model's z = 0 and rotation about z by
//! `tip_theta`, through the snapshot's model-neutral accessors as in
//! `BoomState`) and the scheme's `numerical_dissipation` \[J\] of the step
//! (a term of the energy balance, subtracted like `dissipation`).

use crate::core::Snapshot;

/// The columns of `--csv` (and `replay --csv`).
pub const CSV_HEADER: &str =
    "t,length,speed,tip_x,tip_y,tip_theta,kinetic,strain,gravity,newton_iters,\
     energy_change,gravity_work,grid_kinetic,grid_strain,grid_gravity,dissipation,energy_residual,\
     reaction_axial,reaction_transverse,reaction_moment,hub_work,hub_angle,hub_rate,\
     tip_z,tip_qw,tip_qx,tip_qy,tip_qz,numerical_dissipation";

/// One row under [`CSV_HEADER`]; f64 values print so that they parse back
/// exactly.
pub fn csv_row(s: &Snapshot) -> String {
    let b = &s.energy_balance;
    let r = &s.reaction;
    let q = s.tip_rotation();
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.time,
        s.deployed_length,
        s.applied_speed,
        s.tip.x,
        s.tip.y,
        s.tip.theta,
        s.energy.kinetic,
        s.energy.strain,
        s.energy.gravitational,
        s.newton_iterations,
        b.change,
        b.gravity_work,
        b.grid_kinetic,
        b.grid_strain,
        b.grid_gravity,
        b.dissipation,
        b.residual,
        r.axial_force,
        r.transverse_force,
        r.moment,
        b.hub_work,
        s.hub.angle,
        s.hub.rate,
        s.tip_position()[2],
        q.w,
        q.x,
        q.y,
        q.z,
        b.numerical_dissipation
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::{EnergyBalance, NodePose, TipState};

    /// A row has a value per column; the appended columns hold the tip's
    /// closed-form planar quaternion and the numerical dissipation, read
    /// back exactly.
    #[test]
    fn a_row_has_a_value_per_column_and_the_tip_quaternion_of_theta() {
        let theta = -0.8_f64;
        let s = Snapshot {
            nodes: vec![NodePose::default(); 2],
            tip: TipState {
                x: 1.0,
                theta,
                ..Default::default()
            },
            energy_balance: EnergyBalance {
                numerical_dissipation: 2.5e-4,
                ..Default::default()
            },
            ..Default::default()
        };
        let row = csv_row(&s);
        let names: Vec<&str> = CSV_HEADER.split(',').collect();
        let values: Vec<f64> = row.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(values.len(), names.len());
        let col = |name: &str| values[names.iter().position(|n| *n == name).unwrap()];
        assert_eq!(col("tip_z"), 0.0);
        assert_eq!(col("tip_qw"), (0.5 * theta).cos());
        assert_eq!(col("tip_qz"), (0.5 * theta).sin());
        assert_eq!((col("tip_qx"), col("tip_qy")), (0.0, 0.0));
        assert_eq!(col("numerical_dissipation"), 2.5e-4);
        assert_eq!(&names[..3], ["t", "length", "speed"]);
    }
}
