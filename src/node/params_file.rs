//! `--ros-args --params-file FILE.yaml`: the ROS 2 parameter file form, as
//! `ros2 param dump` writes it and rcl reads it:
//!
//! ```yaml
//! /**:                    # every node; or `boom`, `/boom`, `/sat1/boom`, `/**/boom`
//!   ros__parameters:
//!     publish_rate: 20.0
//!     parent_frame: odom
//!     mount_z: 1.5
//! ```
//!
//! Nested keys make dotted names (`a:` then `b: 1` under it gives `a.b`),
//! as rcl reads them; the node's own parameters have none today, so such a
//! name is refused as unknown, naming the file.
//!
//! Only what the node's parameters need is read: block mappings of
//! scalars (the scalar rules of `-p` values, [`ParamValue::parse`]),
//! comments, `---`. Anything else (sequences, flow collections, anchors,
//! multi-line strings) is refused with the file, the line and what would be
//! accepted, never skipped. As in rcl, `-p` on the command line wins over
//! a file, and of several files the last wins.

use std::path::Path;

use super::args::ParamValue;

/// A parameter file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--params-file {path}, line {line}: {reason}")]
pub struct ParamsFileError {
    pub path: String,
    /// 1-based; 0 for the file as a whole.
    pub line: usize,
    pub reason: String,
}

/// The parameters `text` gives the node `namespace`/`node_name`, in file
/// order (`path` names the file in errors).
pub fn parameters_for(
    path: &str,
    text: &str,
    namespace: &str,
    node_name: &str,
) -> Result<Vec<(String, ParamValue)>, ParamsFileError> {
    let err = |line: usize, reason: String| ParamsFileError {
        path: path.to_owned(),
        line,
        reason,
    };
    // (indent, key) of the open mappings, outermost first.
    let mut open: Vec<(usize, String)> = Vec::new();
    let mut out = Vec::new();
    let mut saw_node = false;
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = strip_comment(raw);
        if line.trim().is_empty() || line.trim() == "---" {
            continue;
        }
        let indent = line.len() - line.trim_start().len();
        if line[..indent].contains('\t') {
            return Err(err(
                line_no,
                "tabs in indentation; indent with spaces".into(),
            ));
        }
        let body = line.trim();
        if body.starts_with('-') || body.starts_with('[') || body.starts_with('{') {
            return Err(err(
                line_no,
                "sequences and flow collections are not read; give each parameter as \
                 `name: value` under `ros__parameters:`"
                    .into(),
            ));
        }
        let Some((key, value)) = split_key(body) else {
            return Err(err(
                line_no,
                format!("`{body}` is not `key: value` or `key:`"),
            ));
        };
        while open.last().is_some_and(|(i, _)| *i >= indent) {
            open.pop();
        }
        let depth = open.len();
        match (depth, value.is_empty()) {
            (0, true) | (1, true) => {}
            (0, false) | (1, false) => {
                return Err(err(
                    line_no,
                    "expected a node key (`/**:`, `boom:`, `/ns/boom:`) holding \
                     `ros__parameters:`"
                        .into(),
                ))
            }
            _ => {}
        }
        if depth == 1 && key != "ros__parameters" {
            return Err(err(
                line_no,
                format!("`{key}:` under a node key; expected `ros__parameters:`"),
            ));
        }
        if !value.is_empty() {
            if value.starts_with(['[', '{', '&', '*', '|', '>']) {
                return Err(err(
                    line_no,
                    format!(
                        "`{value}`: only scalar values are read (a number, true/false, a string)"
                    ),
                ));
            }
            let node_key = &open[0].1;
            if node_matches(node_key, namespace, node_name) {
                saw_node = true;
                let mut name: Vec<&str> = open[2..].iter().map(|(_, k)| k.as_str()).collect();
                name.push(key);
                out.push((name.join("."), ParamValue::parse(value)));
            }
        } else {
            if depth == 1 && node_matches(&open[0].1, namespace, node_name) {
                saw_node = true;
            }
            open.push((indent, key.to_owned()));
        }
    }
    if !saw_node && out.is_empty() {
        let fq = format!("{}/{node_name}", namespace.trim_end_matches('/'));
        // A file for other nodes is fine (rcl ignores it too), but say so
        // if it holds nothing at all for anyone.
        if open.is_empty() && text.lines().all(|l| strip_comment(l).trim().is_empty()) {
            return Err(err(
                0,
                format!("empty; expected parameters for {fq} or /**"),
            ));
        }
    }
    Ok(out)
}

fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if i == 0 || line[..i].ends_with(' ') => return &line[..i],
            _ => {}
        }
    }
    line
}

/// `key: value` or `key:` (the key possibly quoted).
fn split_key(body: &str) -> Option<(&str, &str)> {
    let (key, value) = if let Some(k) = body.strip_suffix(':') {
        (k, "")
    } else {
        let (k, v) = body.split_once(": ")?;
        (k, v.trim())
    };
    let key = key.trim().trim_matches('"').trim_matches('\'');
    (!key.is_empty()).then_some((key, value))
}

/// Whether a node key of the file applies to `namespace`/`node_name`.
fn node_matches(key: &str, namespace: &str, node_name: &str) -> bool {
    let fq = format!("{}/{node_name}", namespace.trim_end_matches('/'));
    match key {
        "/**" | "**" => true,
        k if k == node_name => namespace == "/" || namespace.is_empty(),
        k => {
            k == fq
                || k.strip_prefix("/**")
                    .is_some_and(|rest| fq.ends_with(rest) && rest.starts_with('/'))
        }
    }
}

/// Reads `path` and gives its parameters for the node.
pub fn read(
    path: &Path,
    namespace: &str,
    node_name: &str,
) -> Result<Vec<(String, ParamValue)>, ParamsFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| ParamsFileError {
        path: path.display().to_string(),
        line: 0,
        reason: format!("cannot be read: {e}"),
    })?;
    parameters_for(&path.display().to_string(), &text, namespace, node_name)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "\
# written by hand, as `ros2 param dump` would
/**:
  ros__parameters:
    publish_rate: 20.0   # Hz
    parent_frame: \"odom\"
/sat1/boom:
  ros__parameters:
    mount:
      z: 1.5
    start_paused: true
other_node:
  ros__parameters:
    publish_rate: 1.0
";

    #[test]
    fn parameters_of_the_node_and_of_every_node_are_read() {
        let p = parameters_for("f.yaml", FILE, "/sat1", "boom").unwrap();
        assert_eq!(
            p,
            [
                ("publish_rate".to_owned(), ParamValue::Double(20.0)),
                ("parent_frame".to_owned(), ParamValue::String("odom".into())),
                ("mount.z".to_owned(), ParamValue::Double(1.5)),
                ("start_paused".to_owned(), ParamValue::Bool(true)),
            ]
        );
        // At the root namespace only /** and a bare or absolute name apply.
        let p = parameters_for("f.yaml", FILE, "/", "boom").unwrap();
        assert_eq!(p.len(), 2);
        let p = parameters_for(
            "f.yaml",
            "boom:\n  ros__parameters:\n    a: 1\n",
            "/",
            "boom",
        )
        .unwrap();
        assert_eq!(p, [("a".to_owned(), ParamValue::Integer(1))]);
    }

    #[test]
    fn what_is_not_read_is_refused_naming_the_line() {
        for (text, line, says) in [
            ("/**:\n  ros__parameters:\n    a: [1, 2]\n", 3, "scalar"),
            ("/**:\n  ros__parameters:\n    - a\n", 3, "sequences"),
            ("/**:\n  params:\n    a: 1\n", 2, "ros__parameters"),
            ("publish_rate: 1.0\n", 1, "node key"),
            ("/**:\n\tros__parameters:\n", 2, "tabs"),
        ] {
            let e = parameters_for("bad.yaml", text, "/", "boom").unwrap_err();
            assert_eq!(e.line, line, "{text}: {e}");
            assert!(
                e.to_string().contains(says) && e.to_string().contains("bad.yaml"),
                "{e}"
            );
        }
    }
}
