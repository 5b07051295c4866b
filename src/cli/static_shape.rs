//! `boomsim static`: the static shape at full length.

use std::io::Write;

use clap::Args;

use boomsim::config::{LoadedConfig, Model};
use boomsim::core::spatial::{
    solve_spatial_static, SpatialNodePose, SpatialParams, SpatialStaticProblem,
};
use boomsim::core::{solve_static, StaticProblem};

use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct StaticArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print the shape as JSON: {"length", "tip", "nodes": [...], "stable",
    /// "negative_eigenvalues", "left_unstable": null or
    /// {"negative_eigenvalues", "tip"}}, each pose {x, y, z, qw, qx, qy, qz,
    /// theta}: the section's orientation as a unit quaternion and theta the
    /// angle about z of its axis projected on the x-y plane. The planar
    /// model gives z = 0 and the rotation about z by theta; in the spatial
    /// model (solver.model = "spatial") qw >= 0.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &StaticArgs) -> anyhow::Result<()> {
    let (cfg, model) = args.config.load_model()?;
    let cfg = match model {
        Model::Planar => cfg,
        Model::Spatial(spatial) => return run_spatial(args, &cfg, &spatial),
    };
    let problem = StaticProblem::full_length(&cfg.params);
    let sol = solve_static(&problem)?;
    let tip = sol.tip();
    if let Some(left) = &sol.left_unstable {
        eprintln!(
            "boomsim static: the equilibrium the load stepping reached was unstable ({} negative \
             eigenvalue(s) of the tangent stiffness; tip at x = {:.6} m, y = {:.6} m); left along \
             its unstable mode for the stable one below",
            left.negative_eigenvalues, left.tip.x, left.tip.y
        );
    }
    warn_if_unstable(sol.is_stable(), sol.negative_eigenvalues);
    let json = shape_json(shape_solution!(sol), planar_pose_json);
    let text = format!(
        "static shape of {} ({} elements, L = {:.4} m): tip at x = {:.6} m, y = {:.6} m, \
         theta = {:.2} deg (x/L = {:.4}, y/L = {:.4}); {}",
        cfg.source,
        problem.elements,
        sol.length,
        tip.x,
        tip.y,
        tip.theta.to_degrees(),
        tip.x / sol.length,
        tip.y / sol.length,
        solve_summary(sol.is_stable(), sol.load_steps, sol.newton_iterations)
    );
    print_shape(args, json, text)
}

/// Prints the shape: its JSON with `--json`, else its text line.
fn print_shape(args: &StaticArgs, json: serde_json::Value, text: String) -> anyhow::Result<()> {
    let out = if args.json { json.to_string() } else { text };
    writeln!(std::io::stdout(), "{out}")?;
    Ok(())
}

/// The end of the text line: whether the equilibrium is stable, and what
/// the solve took.
fn solve_summary(
    stable: bool,
    load_steps: impl std::fmt::Display,
    newton_iterations: impl std::fmt::Display,
) -> String {
    let stability = if stable { "stable" } else { "UNSTABLE" };
    format!("{stability}; {load_steps} load steps, {newton_iterations} Newton iterations")
}

/// `boomsim static` in the spatial model.
fn run_spatial(
    args: &StaticArgs,
    cfg: &LoadedConfig,
    spatial: &SpatialParams,
) -> anyhow::Result<()> {
    let problem = SpatialStaticProblem::full_length(&cfg.params, spatial);
    let sol = solve_spatial_static(&problem)?;
    let tip = sol.tip();
    if let Some(left) = &sol.left_unstable {
        let [x, y, z] = left.tip.position;
        eprintln!(
            "boomsim static: the equilibrium the load stepping reached was unstable ({} negative \
             eigenvalue(s) of the tangent stiffness, tip at x = {x:.6} m, y = {y:.6} m, \
             z = {z:.6} m); left along its unstable mode for the stable one below",
            left.negative_eigenvalues
        );
    }
    warn_if_unstable(sol.is_stable(), sol.negative_eigenvalues);
    let json = shape_json(shape_solution!(sol), spatial_pose_json);
    let [x, y, z] = tip.position;
    let text = format!(
        "static shape of {} (spatial model, {} elements, L = {:.4} m): tip at x = {x:.6} m, \
         y = {y:.6} m, z = {z:.6} m (x/L = {:.4}, y/L = {:.4}, z/L = {:.4}); {}",
        cfg.source,
        problem.elements,
        sol.length,
        x / sol.length,
        y / sol.length,
        z / sol.length,
        solve_summary(sol.is_stable(), sol.load_steps, sol.newton_iterations)
    );
    print_shape(args, json, text)
}

/// A planar node's pose in the spatial model's form: z = 0 and the
/// rotation about z by theta (`SectionRotation::about_z`, the quaternion
/// the recordings carry), with theta itself.
fn planar_pose_json(n: &boomsim::core::NodePose) -> serde_json::Value {
    let q = boomsim::core::SectionRotation::about_z(n.theta);
    serde_json::json!({
        "x": n.x, "y": n.y, "z": 0.0, "qw": q.w, "qx": q.x, "qy": q.y, "qz": q.z,
        "theta": n.theta,
    })
}

/// A spatial node's pose: position, quaternion, and the angle about z of the
/// section axis projected on the x-y plane.
fn spatial_pose_json(n: &SpatialNodePose) -> serde_json::Value {
    let [x, y, z] = n.position;
    let [qw, qx, qy, qz] = n.rotation;
    let axis = n.rotation_matrix().column(0).into_owned();
    serde_json::json!({
        "x": x, "y": y, "z": z, "qw": qw, "qx": qx, "qy": qy, "qz": qz,
        "theta": axis.y.atan2(axis.x),
    })
}

/// What the JSON of a static shape is made of, either model's (`P`: its
/// node pose).
struct ShapeSolution<'a, P> {
    length: f64,
    /// Base to tip.
    nodes: &'a [P],
    negative_eigenvalues: usize,
    /// The unstable equilibrium left: its negative eigenvalues and tip.
    left_unstable: Option<(usize, &'a P)>,
}

/// The [`ShapeSolution`] of a static solution of either model
/// (`StaticSolution`, `SpatialStaticSolution`: their fields have the same
/// names and meanings).
macro_rules! shape_solution {
    ($sol:expr) => {
        ShapeSolution {
            length: $sol.length,
            nodes: &$sol.nodes,
            negative_eigenvalues: $sol.negative_eigenvalues,
            left_unstable: $sol
                .left_unstable
                .as_ref()
                .map(|u| (u.negative_eigenvalues, &u.tip)),
        }
    };
}
use shape_solution;

/// The JSON of a static shape, each pose written by `pose`.
fn shape_json<P>(
    shape: ShapeSolution<'_, P>,
    pose: impl Fn(&P) -> serde_json::Value,
) -> serde_json::Value {
    let left_unstable = shape.left_unstable.map(|(negative_eigenvalues, tip)| {
        serde_json::json!({"negative_eigenvalues": negative_eigenvalues, "tip": pose(tip)})
    });
    let nodes: Vec<serde_json::Value> = shape.nodes.iter().map(&pose).collect();
    serde_json::json!({
        "length": shape.length,
        "tip": shape.nodes.last().map(&pose),
        "nodes": nodes,
        "stable": shape.negative_eigenvalues == 0,
        "negative_eigenvalues": shape.negative_eigenvalues,
        "left_unstable": left_unstable,
    })
}

/// Warns on stderr of an equilibrium that is unstable (no stable one was
/// found from it), either model's.
fn warn_if_unstable(stable: bool, negative_eigenvalues: usize) {
    if !stable {
        eprintln!(
            "boomsim static: warning: this equilibrium is UNSTABLE ({negative_eigenvalues} \
             negative eigenvalue(s) of the tangent stiffness) and no stable one was found from it"
        );
    }
}
