//! What the spatial model's [`crate::core::Simulation`] reads and sets of a
//! [`SpatialDeployment`]: the drive, the commands and the hub (the methods
//! both models share, `drive_methods` of
//! [`crate::core::dynamics::command`], stated here for the rod), the whole
//! [`Snapshot`] of its state (the layout is documented in
//! [`crate::core::spatial::model`]), the drive's limits changed at run
//! time, and the clock kept through a restart. A child module of
//! [`super`], so that it reads the rod's fields without widening them; it
//! changes none of the rod's physics.

use crate::core::params::DeploymentParams;
use crate::core::snapshot::{
    ElementForces, ElementOutOfPlane, Energies, GuideReaction, NodeMomentum, NodeOutOfPlane,
    NodePose, OutOfPlane, ReactionOutOfPlane, SectionRotation, Snapshot, TipState,
};

use super::{SpatialDeployStepInfo, SpatialDeployment};
use crate::core::dynamics::command::drive_methods;

/// The drive, the commands and the hub, with the planar model's methods
/// and rules (written once, [`crate::core::dynamics::command`]).
impl SpatialDeployment {
    drive_methods!(deployment: problem.deployment);
}

impl SpatialDeployment {
    /// The state after the last step into `out` (reusing its buffers),
    /// with `last`, the books of that step.
    pub(crate) fn write_snapshot(&self, last: &SpatialDeployStepInfo, out: &mut Snapshot) {
        let n = self.problem.elements;
        let l = self.length / n as f64;
        out.time = self.time;
        out.step = self.steps;
        self.write_drive(out);
        out.newton_iterations = last.newton_iterations;
        out.newton_residual = last.residual;
        let spatial = out.out_of_plane.get_or_insert_with(OutOfPlane::default);
        out.nodes.clear();
        out.momenta.clear();
        spatial.nodes.clear();
        for (i, q) in self.q.iter().enumerate() {
            let rotation = SectionRotation {
                w: q.w,
                x: q.v[0],
                y: q.v[1],
                z: q.v[2],
            };
            let normal = rotation.axis(0);
            out.nodes.push(NodePose {
                x: self.r[3 * i],
                y: self.r[3 * i + 1],
                theta: normal[1].atan2(normal[0]),
            });
            out.momenta.push(NodeMomentum {
                px: self.p[3 * i],
                py: self.p[3 * i + 1],
                ptheta: self.pi[i][2],
            });
            spatial.nodes.push(NodeOutOfPlane {
                z: self.r[3 * i + 2],
                rotation,
            });
        }
        out.elements.clear();
        spatial.elements.clear();
        for e in 0..n {
            let strains = Self::element_of(&self.r, &self.q, e).strains(l);
            let (force, moment) = strains.resultants(&self.problem.section);
            out.elements.push(ElementForces {
                axial_force: force[0],
                shear_force: force[1],
                bending_moment: moment[2],
            });
            spatial.elements.push(ElementOutOfPlane {
                lateral_shear_force: force[2],
                torsional_moment: moment[0],
                lateral_bending_moment: moment[1],
            });
        }
        let reaction = &last.reaction;
        out.reaction = GuideReaction {
            axial_force: reaction.force[0],
            transverse_force: reaction.force[1],
            moment: reaction.moment[2],
        };
        spatial.reaction = ReactionOutOfPlane {
            lateral_force: reaction.force[2],
            torsional_moment: reaction.moment[0],
            lateral_moment: reaction.moment[1],
        };
        out.energy = Energies {
            kinetic: self.energy.kinetic,
            strain: self.energy.strain,
            gravitational: self.energy.gravity,
        };
        out.energy_balance = last.balance;
        let tip = self.node(n);
        out.tip = TipState {
            x: tip.position[0],
            y: tip.position[1],
            theta: out.nodes[n].theta,
            vx: tip.velocity[0],
            vy: tip.velocity[1],
            omega: tip.angular_velocity[2],
        };
    }

    /// The drive's settings (its limits) from the next step on.
    pub(crate) fn set_drive(&mut self, deployment: &DeploymentParams) {
        self.problem.deployment = deployment.clone();
    }

    /// Takes over `old`'s clock, step count and command counts (a restart
    /// keeping the clock).
    pub(crate) fn keep_clock_of(&mut self, old: &SpatialDeployment) {
        self.time = old.time;
        self.steps = old.steps;
        self.cuts = old.cuts;
        self.commands.rejected = old.commands.rejected;
        self.commands.clamped = old.commands.clamped;
    }
}
