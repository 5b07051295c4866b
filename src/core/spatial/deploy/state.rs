//! Setting the state of a [`SpatialDeployment`] whose grid is at rest (the
//! drive stopped or the rod released): positions, rotations and
//! velocities, turned into the momenta the step carries. A child module of
//! [`super`], so that it reads the rod's fields without widening them.

use nalgebra::Vector3;

use super::super::dynamics::{SpatialDynamicsError, SpatialNodeState};
use super::super::rotation::Quat;
use super::SpatialDeployment;

impl SpatialDeployment {
    /// Sets every node's state (root first) on the current grid, which must
    /// be at rest (applied speed 0, or released): `p = rhoA M1 u` (plus
    /// the tip body's `m u_n`) and `pi_i = R_i J_i W_i`. A clamped root
    /// keeps its position and rotation (the guide's) and must be given at
    /// rest; the rod must not sit on a turning hub.
    pub fn set_state(&mut self, nodes: &[SpatialNodeState]) -> Result<(), SpatialDynamicsError> {
        let invalid = |what: &'static str, value: String, accepted: &'static str| {
            Err(SpatialDynamicsError::Invalid {
                what,
                value,
                accepted,
            })
        };
        let n = self.problem.elements;
        if nodes.len() != n + 1 {
            return invalid("node states", nodes.len().to_string(), "elements + 1");
        }
        if !self.released && (self.speed != 0.0 || self.hub.moving) {
            return invalid(
                "the grid of set_state",
                format!("speed {:?}, turning hub {}", self.speed, self.hub.moving),
                "a rod at rest on its grid (applied speed 0, fixed base) or released",
            );
        }
        for (i, s) in nodes.iter().enumerate() {
            let all = s.position.iter().chain(&s.rotation).chain(&s.velocity);
            if !all.chain(&s.angular_velocity).all(|x| x.is_finite()) {
                return invalid("a node state", format!("node {i}: {s:?}"), "finite numbers");
            }
            if (s.rotation.iter().map(|x| x * x).sum::<f64>().sqrt() - 1.0).abs() > 1e-6 {
                return invalid(
                    "a node rotation",
                    format!("node {i}: {:?}", s.rotation),
                    "a unit quaternion [w, x, y, z]",
                );
            }
        }
        let root = &nodes[0];
        let moving_root = root.velocity.iter().chain(&root.angular_velocity);
        if !self.released && moving_root.clone().any(|x| *x != 0.0) {
            return invalid(
                "the clamped root's velocity",
                format!("{:?} {:?}", root.velocity, root.angular_velocity),
                "zero",
            );
        }
        let first = self.first_free();
        let grid = self.grid();
        let l = grid.element_length();
        for (i, s) in nodes.iter().enumerate().skip(first) {
            let [w, x, y, z] = s.rotation;
            self.q[i] = Quat { w, v: [x, y, z] }.normalized();
            self.r[3 * i..3 * i + 3].copy_from_slice(&s.position);
            let body = self.q[i].rotate_back(&s.angular_velocity);
            let j = self.body_inertia(i, l);
            self.pi[i] = Vector3::from(self.q[i].rotate(&[0, 1, 2].map(|k| j[k] * body[k])));
        }
        let mu = self.density[0];
        self.p.fill(0.0);
        for e in 0..n {
            let m1 = grid.element_kinetic(e).m1;
            for side in 0..2 {
                for c in 0..3 {
                    let (ua, ub) = (nodes[e].velocity[c], nodes[e + 1].velocity[c]);
                    self.p[3 * (e + side) + c] += mu * (m1[(side, 0)] * ua + m1[(side, 1)] * ub);
                }
            }
        }
        if let Some(t) = &self.problem.tip {
            for c in 0..3 {
                self.p[3 * n + c] += t.mass * nodes[n].velocity[c];
            }
        }
        self.prev_h = 0.0;
        self.observe_state();
        Ok(())
    }
}
