//! The README's parameter table is the node's parameter table.
//!
//! Invariant: the markdown table under the README's **Parameters** (the
//! lines from the header `| parameter | type | ...` to the first line
//! that is not a table row) equals, line for line, what
//! `boomsim::node::param_table::markdown_table` renders from
//! `PARAMETERS`, the one table the settings, the parameter services,
//! `describe_parameters` and the live view read. A parameter added,
//! renamed, retyped, given another range, or made run-time in the code
//! and not in the README (or the other way round) fails here, naming the
//! first differing line and printing the table to paste.
#![cfg(feature = "ros2")]

use boomsim::node::param_table::{markdown_table, PARAMETERS};

#[test]
fn readme_parameter_table_is_the_node_s_table() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let expected = markdown_table();
    let header = expected.lines().next().unwrap();
    let start = readme
        .find(&format!("\n{header}\n"))
        .expect("the README's parameter table (its header line)")
        + 1;
    let listed: Vec<&str> = readme[start..]
        .lines()
        .take_while(|l| l.starts_with('|'))
        .collect();
    let wanted: Vec<&str> = expected.lines().collect();
    for (i, (got, want)) in listed.iter().zip(&wanted).enumerate() {
        assert_eq!(
            got, want,
            "README parameter table, line {i}; the table is:\n{expected}"
        );
    }
    assert_eq!(
        listed.len(),
        wanted.len(),
        "README parameter table: {} lines, the code's has {}; the table is:\n{expected}",
        listed.len(),
        wanted.len()
    );
    // Two lines of header, one a parameter.
    assert_eq!(wanted.len(), PARAMETERS.len() + 2);
}
