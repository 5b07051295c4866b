//! `boomsim static`: the static shape at full length.

use std::io::Write;

use clap::Args;

use boomsim::core::{solve_static, StaticProblem};

use super::ConfigArgs;

#[derive(Debug, Args, PartialEq)]
pub struct StaticArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print the shape as JSON: {"length", "tip": {x, y, theta}, "nodes": [...]}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &StaticArgs) -> anyhow::Result<()> {
    let cfg = args.config.load()?;
    let problem = StaticProblem::full_length(&cfg.params);
    let sol = solve_static(&problem)?;
    let tip = sol.tip();
    if args.json {
        let nodes: Vec<_> = sol
            .nodes
            .iter()
            .map(|n| serde_json::json!({"x": n.x, "y": n.y, "theta": n.theta}))
            .collect();
        let out = serde_json::json!({
            "length": sol.length,
            "tip": {"x": tip.x, "y": tip.y, "theta": tip.theta},
            "nodes": nodes,
        });
        writeln!(std::io::stdout(), "{out}")?;
    } else {
        writeln!(
            std::io::stdout(),
            "static shape of {} ({} elements, L = {:.4} m): tip at x = {:.6} m, y = {:.6} m, \
             theta = {:.2} deg (x/L = {:.4}, y/L = {:.4}); {} load steps, {} Newton iterations",
            cfg.source,
            problem.elements,
            sol.length,
            tip.x,
            tip.y,
            tip.theta.to_degrees(),
            tip.x / sol.length,
            tip.y / sol.length,
            sol.load_steps,
            sol.newton_iterations
        )?;
    }
    Ok(())
}
