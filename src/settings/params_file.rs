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
//!
//! Within a file, each node section and each key within a section is
//! given once; a repeat is refused naming both lines (YAML leaves a
//! duplicate key's meaning to the reader). The node's own section and a
//! wildcard one (`/**`, `/**/boom`) may both be present: then, as rclcpp
//! applies them (`parameter_map_from`, the matching sections in file
//! order, a later value replacing an earlier one), the section further
//! down the file wins, wildcard or not.

use std::path::Path;

use super::args::{resolve_name, ParamValue};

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
    // The line of each key seen, by its path (`key_path`).
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let Some((indent, key, value)) = entry(raw).map_err(|e| err(line_no, e))? else {
            continue;
        };
        while open.last().is_some_and(|(i, _)| *i >= indent) {
            open.pop();
        }
        if let Some(reason) =
            repeated(&mut seen, &open, key, line_no).or_else(|| misplaced(open.len(), key, value))
        {
            return Err(err(line_no, reason));
        }
        if value.is_empty() {
            open.push((indent, key.to_owned()));
        } else if node_matches(&open[0].1, namespace, node_name) {
            let mut name: Vec<&str> = open[2..].iter().map(|(_, k)| k.as_str()).collect();
            name.push(key);
            out.push((name.join("."), ParamValue::parse(value)));
        }
    }
    // A file for other nodes is fine (rcl ignores it too), but say so if
    // it holds nothing at all for anyone.
    if is_empty(text) {
        let fq = resolve_name("~", namespace, node_name);
        return Err(err(
            0,
            format!("empty; expected parameters for {fq} or /**"),
        ));
    }
    Ok(out)
}

/// One line read: its indent, key and value (empty for `key:`, which
/// opens a mapping), `None` for a blank line, a comment or `---`, or why
/// it is not read (tabs, sequences, flow collections, no `key:`).
fn entry(raw: &str) -> Result<Option<(usize, &str, &str)>, String> {
    let line = strip_comment(raw);
    if line.trim().is_empty() || line.trim() == "---" {
        return Ok(None);
    }
    let indent = line.len() - line.trim_start().len();
    if line[..indent].contains('\t') {
        return Err("tabs in indentation; indent with spaces".into());
    }
    let body = line.trim();
    if body.starts_with('-') || body.starts_with('[') || body.starts_with('{') {
        return Err(
            "sequences and flow collections are not read; give each parameter as \
                    `name: value` under `ros__parameters:`"
                .into(),
        );
    }
    let (key, value) =
        split_key(body).ok_or_else(|| format!("`{body}` is not `key: value` or `key:`"))?;
    Ok(Some((indent, key, value)))
}

/// Why a key at `depth` (0: a node key, 1: the one key under it,
/// `ros__parameters`; deeper: a parameter or a group of them) with
/// `value` (empty: it opens a mapping) is refused, if it is.
fn misplaced(depth: usize, key: &str, value: &str) -> Option<String> {
    if depth <= 1 && !value.is_empty() {
        return Some(
            "expected a node key (`/**:`, `boom:`, `/ns/boom:`) holding `ros__parameters:`".into(),
        );
    }
    if depth == 1 && key != "ros__parameters" {
        return Some(format!(
            "`{key}:` under a node key; expected `ros__parameters:`"
        ));
    }
    not_scalar(value)
}

/// Why a value is not read, if it is not a scalar (a flow collection, an
/// anchor or alias, a block string).
fn not_scalar(value: &str) -> Option<String> {
    value
        .starts_with(['[', '{', '&', '*', '|', '>'])
        .then(|| format!("`{value}`: only scalar values are read (a number, true/false, a string)"))
}

/// Whether a file holds nothing but blank lines and comments.
fn is_empty(text: &str) -> bool {
    text.lines().all(|l| strip_comment(l).trim().is_empty())
}

/// Every key once: a node section (`boom` and `/boom` are one node, as
/// rclcpp reads them), and a key within one. The refusal of a repeat,
/// naming the first line, if `key` (under `open`) was seen before.
fn repeated(
    seen: &mut std::collections::HashMap<String, usize>,
    open: &[(usize, String)],
    key: &str,
    line_no: usize,
) -> Option<String> {
    let first = seen.insert(key_path(open, key), line_no)?;
    Some(format!(
        "`{key}:` again (first on line {first}): {}; give each once",
        if open.is_empty() {
            "a node section given twice"
        } else {
            "a duplicate key"
        }
    ))
}

/// A key's place in the file: its node section (with the leading `/`
/// rclcpp adds) and the keys above it, joined by newlines (no key holds
/// one).
fn key_path(open: &[(usize, String)], key: &str) -> String {
    let node = |k: &str| {
        if k.starts_with('/') {
            k.to_owned()
        } else {
            format!("/{k}")
        }
    };
    let mut path: Vec<String> = open.iter().map(|(_, k)| k.clone()).collect();
    path.push(key.to_owned());
    path[0] = node(&path[0]);
    path.join("\n")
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
    // `~` is the node's fully qualified name.
    let fq = resolve_name("~", namespace, node_name);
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

/// The largest parameter file read \[bytes\]. A parameter file of the node
/// is under a kilobyte (19 parameters); `--params-file /dev/zero` read
/// until the machine ran out of memory (issue 22). As
/// [`crate::config::MAX_CONFIG_BYTES`].
pub const MAX_PARAMS_FILE_BYTES: u64 = 1 << 20;

/// Reads `path` (at most [`MAX_PARAMS_FILE_BYTES`]) and gives its
/// parameters for the node.
pub fn read(
    path: &Path,
    namespace: &str,
    node_name: &str,
) -> Result<Vec<(String, ParamValue)>, ParamsFileError> {
    use std::io::Read;
    let shown = path.display().to_string();
    let err = |reason: String| ParamsFileError {
        path: shown.clone(),
        line: 0,
        reason,
    };
    if path.is_dir() {
        return Err(err("is a directory, not a YAML file".into()));
    }
    let file = std::fs::File::open(path).map_err(|e| err(format!("cannot be read: {e}")))?;
    let mut bytes = Vec::new();
    file.take(MAX_PARAMS_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| err(format!("cannot be read: {e}")))?;
    if bytes.len() as u64 > MAX_PARAMS_FILE_BYTES {
        return Err(err(format!(
            "larger than {MAX_PARAMS_FILE_BYTES} bytes (MAX_PARAMS_FILE_BYTES): a parameter file \
             of this node is under a kilobyte; is it the right file?"
        )));
    }
    let text = String::from_utf8(bytes).map_err(|_| err("is not UTF-8 text".into()))?;
    parameters_for(&shown, &text, namespace, node_name)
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

    /// Issue 22: duplicates were accepted silently. Refused by line: a key
    /// twice in a section, a node section twice (`boom` and `/boom` are
    /// one node to rclcpp), `ros__parameters` twice.
    #[test]
    fn duplicate_keys_and_sections_are_refused_naming_both_lines() {
        for (text, line, first) in [
            (
                "/**:\n  ros__parameters:\n    mount_z: 1.0\n    mount_z: 2.0\n",
                4,
                3,
            ),
            (
                "boom:\n  ros__parameters:\n    a: 1\n/boom:\n  ros__parameters:\n    b: 1\n",
                4,
                1,
            ),
            (
                "/**:\n  ros__parameters:\n    a: 1\n  ros__parameters:\n    b: 1\n",
                4,
                2,
            ),
            (
                "/**:\n  ros__parameters:\n    mount:\n      z: 1\n    mount:\n      x: 1\n",
                5,
                3,
            ),
        ] {
            let e = parameters_for("dup.yaml", text, "/", "boom").unwrap_err();
            assert_eq!(e.line, line, "{text}: {e}");
            assert!(
                e.reason.contains(&format!("first on line {first}")),
                "{text}: {e}"
            );
        }
        // The same key in two different sections is no duplicate.
        let two = "/**:\n  ros__parameters:\n    a: 1\nother:\n  ros__parameters:\n    a: 2\n";
        assert!(parameters_for("f.yaml", two, "/", "boom").is_ok());
    }

    /// The precedence of rclcpp: of the sections that match the node, the
    /// one further down the file wins, wildcard or named (rclcpp's
    /// `parameter_map_from` appends matching sections in file order and a
    /// later value replaces an earlier one). Checked through the settings,
    /// where the last value given is the one in force.
    #[test]
    fn of_a_wildcard_and_the_named_section_the_later_in_the_file_wins() {
        let named_last = "/**:\n  ros__parameters:\n    mount_z: 1.0\n\
                          /sat1/boom:\n  ros__parameters:\n    mount_z: 2.0\n";
        let wildcard_last = "/sat1/boom:\n  ros__parameters:\n    mount_z: 2.0\n\
                             /**:\n  ros__parameters:\n    mount_z: 1.0\n";
        for (text, wins) in [(named_last, 2.0), (wildcard_last, 1.0)] {
            let dir = std::env::temp_dir().join(format!(
                "boomsim-params-precedence-{}-{wins}",
                std::process::id()
            ));
            std::fs::create_dir_all(&dir).unwrap();
            let file = dir.join("p.yaml");
            std::fs::write(&file, text).unwrap();
            let r = super::super::NodeRequest {
                ros_args: vec![
                    "--ros-args".into(),
                    "-r".into(),
                    "__ns:=/sat1".into(),
                    "--params-file".into(),
                    file.display().to_string(),
                ],
                ..Default::default()
            };
            let s = super::super::NodeSettings::resolve(&r, &|_| None).unwrap();
            assert_eq!(s.mount.position[2], wins, "{text}");
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    /// Issue 22: `--params-file /dev/zero` read until out of memory.
    #[test]
    fn a_params_file_beyond_the_limit_is_refused_unread() {
        let e = read(Path::new("/dev/zero"), "/", "boom").unwrap_err();
        assert!(
            e.to_string().contains("MAX_PARAMS_FILE_BYTES") && e.to_string().contains("/dev/zero"),
            "{e}"
        );
        let e = read(Path::new("/"), "/", "boom").unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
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
