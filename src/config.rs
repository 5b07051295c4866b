//! Configuration files: TOML in `config/`, parsed with serde
//! (`deny_unknown_fields`), with `--set KEY=VALUE` overrides.
//!
//! An override addresses a dotted key of the file (`beam.axial_stiffness`,
//! `environment.gravity`, ...) and its value is TOML value syntax
//! (`2.5`, `"hold"`, `[0.0, -9.81]`). Overrides are applied to the parsed
//! document before it is turned into [`Params`], so they are validated
//! exactly like the file: unknown keys and wrong types are refused with the
//! key named. The effective configuration is kept as TOML text, so a
//! recording can store exactly what ran.

use std::path::{Path, PathBuf};

use crate::core::spatial::{
    check_spatial_support, SpatialBeamParams, SpatialParams, SPATIAL_BEAM_KEYS,
};
use crate::core::{ParamError, Params, Simulation};

pub use crate::core::spatial::Model;

/// The embedded default configuration (`config/default.toml`).
pub const DEFAULT_TOML: &str = include_str!("../config/default.toml");

/// The largest configuration file read \[bytes\]: a configuration is a few
/// kilobytes; anything beyond this (`--config /dev/zero`, a log file given
/// by mistake) is refused before it is read into memory.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The longest value quoted back in an error message [characters]; longer
/// ones are cut, with their length said.
const MAX_QUOTED_CHARS: usize = 80;

/// A configuration that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read configuration file {path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "configuration file {path} is larger than {limit} bytes (the limit of a configuration \
         file, MAX_CONFIG_BYTES): is it the right file?"
    )]
    TooLarge { path: PathBuf, limit: u64 },
    #[error("{origin}: not valid TOML: {message}")]
    Syntax { origin: String, message: String },
    #[error("{origin}: {message}")]
    Schema { origin: String, message: String },
    #[error("{origin}{where_}: `{key}`: {message}; accepted: {accepted}")]
    Type {
        origin: String,
        /// `", line N"` when the key is on a line of the file.
        where_: String,
        key: String,
        message: String,
        accepted: String,
    },
    #[error("--set {arg:?}: expected KEY=VALUE with a dotted key such as beam.axial_stiffness=900 ({reason})")]
    OverrideSyntax { arg: String, reason: String },
    #[error("--set {key}: unknown key; accepted keys are the dotted keys of the configuration file, e.g. {examples}")]
    UnknownKey { key: String, examples: String },
    #[error("{origin}: {source}")]
    Invalid {
        origin: String,
        #[source]
        source: ParamError,
    },
}

/// A loaded, validated configuration.
#[derive(Debug, Clone)]
pub struct LoadedConfig {
    pub params: Params,
    /// The effective configuration (file plus overrides) as TOML.
    pub toml_text: String,
    /// Where it came from: a file path or "embedded default", plus overrides.
    pub source: String,
    /// The model it asks for (`solver.model`) and what that model adds to
    /// [`Self::params`].
    pub model: Model,
}

impl LoadedConfig {
    /// The simulation of this configuration, in its model
    /// ([`Simulation::of_model`]).
    pub fn simulation(&self) -> Result<Simulation, ParamError> {
        Simulation::of_model(self.params.clone(), &self.model)
    }
}

/// Loads `path` (or the embedded default) and applies `sets` overrides,
/// in either model ([`LoadedConfig::model`]).
pub fn load(path: Option<&Path>, sets: &[String]) -> Result<LoadedConfig, ConfigError> {
    let (text, origin) = read_config(path)?;
    from_toml_str(&text, &origin, sets)
}

/// [`load`], the model also returned apart.
pub fn load_model(
    path: Option<&Path>,
    sets: &[String],
) -> Result<(LoadedConfig, Model), ConfigError> {
    let (text, origin) = read_config(path)?;
    from_toml_str_model(&text, &origin, sets)
}

fn read_config(path: Option<&Path>) -> Result<(String, String), ConfigError> {
    Ok(match path {
        Some(p) => (read_bounded(p)?, p.display().to_string()),
        None => (
            DEFAULT_TOML.to_string(),
            "embedded default configuration".to_string(),
        ),
    })
}

/// Reads a configuration file of at most [`MAX_CONFIG_BYTES`].
fn read_bounded(path: &Path) -> Result<String, ConfigError> {
    use std::io::Read;
    let read_error = |source| ConfigError::Read {
        path: path.to_path_buf(),
        source,
    };
    if path.is_dir() {
        return Err(read_error(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "it is a directory, not a TOML file",
        )));
    }
    let file = std::fs::File::open(path).map_err(read_error)?;
    let mut bytes = Vec::new();
    file.take(MAX_CONFIG_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        return Err(ConfigError::TooLarge {
            path: path.to_path_buf(),
            limit: MAX_CONFIG_BYTES,
        });
    }
    String::from_utf8(bytes).map_err(|_| {
        read_error(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "not UTF-8 text",
        ))
    })
}

/// Parses configuration text of either model; `origin` names it in
/// error messages.
pub fn from_toml_str(
    text: &str,
    origin: &str,
    sets: &[String],
) -> Result<LoadedConfig, ConfigError> {
    Ok(from_toml_str_model(text, origin, sets)?.0)
}

/// [`from_toml_str`], the model also returned apart.
pub fn from_toml_str_model(
    text: &str,
    origin: &str,
    sets: &[String],
) -> Result<(LoadedConfig, Model), ConfigError> {
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
        origin: origin.to_string(),
        message: quote_bounded(&e.to_string()),
    })?;
    // Check the file itself before overrides, so its errors name the file
    // and the line.
    to_params_and_model(&doc, origin, Some(text))?;
    for set in sets {
        apply_override(&mut doc, set)?;
    }
    let full_origin = if sets.is_empty() {
        origin.to_string()
    } else {
        let sets: Vec<String> = sets.iter().map(|s| quote_bounded(s)).collect();
        format!("{origin} with --set {}", sets.join(" --set "))
    };
    let (params, model) = to_params_and_model(&doc, &full_origin, None)?;
    let serialized = match model {
        Model::Planar => toml::to_string(&params),
        // The spatial keys are not in `Params`: the document itself.
        Model::Spatial(_) => toml::to_string(&doc),
    };
    let toml_text = serialized.map_err(|e| ConfigError::Schema {
        origin: full_origin.clone(),
        message: e.to_string(),
    })?;
    let loaded = LoadedConfig {
        params,
        toml_text,
        source: full_origin,
        model: model.clone(),
    };
    Ok((loaded, model))
}

/// Where a configuration document came from, to name a key in an error:
/// its origin and, if known, its text (for the key's line).
#[derive(Clone, Copy)]
struct DocumentOrigin<'a> {
    origin: &'a str,
    text: Option<&'a str>,
}

impl DocumentOrigin<'_> {
    /// [`ConfigError::Type`] for `key`, with its line where the text has it.
    fn type_error(&self, key: &str, message: String, accepted: &str) -> ConfigError {
        ConfigError::Type {
            origin: self.origin.to_string(),
            where_: self
                .text
                .and_then(|t| line_of_key(t, key))
                .map(|line| format!(", line {line}"))
                .unwrap_or_default(),
            key: key.to_string(),
            message,
            accepted: accepted.to_string(),
        }
    }
}

/// `solver.model`, taken out of `doc`: whether it is `"spatial"` (absent
/// or `"planar"`: the planar model).
fn take_model_is_spatial(doc: &mut toml::Table, at: DocumentOrigin) -> Result<bool, ConfigError> {
    match take_key(doc, "solver", "model") {
        None => Ok(false),
        Some(v) => match v.as_str() {
            Some("planar") => Ok(false),
            Some("spatial") => Ok(true),
            _ => Err(at.type_error(
                "solver.model",
                format!("unknown model {}", quote_bounded(&v.to_string())),
                "\"planar\" (the default) or \"spatial\"",
            )),
        },
    }
}

/// Refuses, by name, the first key of the spatial model's `[beam]` in a
/// planar document.
fn refuse_spatial_beam_keys(doc: &mut toml::Table, at: DocumentOrigin) -> Result<(), ConfigError> {
    match SPATIAL_BEAM_KEYS
        .iter()
        .find(|name| take_key(doc, "beam", name).is_some())
    {
        Some(name) => Err(at.type_error(
            &format!("beam.{name}"),
            "a key of the spatial model only".into(),
            "no such key in the planar model (solver.model = \"planar\", the default); \
             set solver.model = \"spatial\" to use it",
        )),
        None => Ok(()),
    }
}

/// The spatial model's `[beam]` keys ([`SPATIAL_BEAM_KEYS`]), taken out of
/// `doc`: each required, each a number.
fn take_spatial_beam(
    doc: &mut toml::Table,
    at: DocumentOrigin,
) -> Result<SpatialBeamParams, ConfigError> {
    let mut values = [0.0; 5];
    for (value, name) in values.iter_mut().zip(SPATIAL_BEAM_KEYS) {
        let key = format!("beam.{name}");
        *value = match take_key(doc, "beam", name) {
            None => {
                return Err(at.type_error(
                    &key,
                    "missing: the spatial model requires it".into(),
                    accepted_for(&key),
                ))
            }
            Some(v) => number(&v).ok_or_else(|| {
                at.type_error(
                    &key,
                    format!("found {}", quote_bounded(&v.to_string())),
                    accepted_for(&key),
                )
            })?,
        };
    }
    Ok(SpatialBeamParams {
        lateral_bending_stiffness: values[0],
        lateral_shear_stiffness: values[1],
        torsional_stiffness: values[2],
        lateral_rotary_inertia_per_length: values[3],
        polar_inertia_per_length: values[4],
    })
}

/// `doc` as [`Params`] and its [`Model`]: `solver.model` and the keys of
/// the spatial model are taken out of (a copy of) the document, checked,
/// and the rest read as the planar parameters.
fn to_params_and_model(
    doc: &toml::Table,
    origin: &str,
    text: Option<&str>,
) -> Result<(Params, Model), ConfigError> {
    let mut doc = doc.clone();
    let at = DocumentOrigin { origin, text };
    if !take_model_is_spatial(&mut doc, at)? {
        refuse_spatial_beam_keys(&mut doc, at)?;
        return Ok((to_params(&doc, origin, text)?, Model::Planar));
    }
    let beam = take_spatial_beam(&mut doc, at)?;
    // The tip body turns about every axis here: its `[Jx, Jy, Jz]` are
    // checked below, not by the planar rule (Jz only) of `Params`.
    let tip = doc.remove("tip");
    let gravity = spatial_gravity(&mut doc)
        .map_err(|found| at.type_error("environment.gravity", found, ACCEPTED_SPATIAL_GRAVITY))?;
    let mut params = to_params(&doc, origin, text)?;
    if let Some(table) = tip {
        params.tip = Some(spatial_tip(table, origin, text)?);
    }
    check_spatial_support(&params).map_err(|source| {
        at.type_error(
            source.key,
            format!("{} is not taken by the spatial model yet", source.value),
            &source.accepted,
        )
    })?;
    let spatial = SpatialParams { beam, gravity };
    spatial.validate().map_err(|source| ConfigError::Invalid {
        origin: origin.to_string(),
        source,
    })?;
    Ok((params, Model::Spatial(spatial)))
}

/// The spatial model's `[tip]`: read as the planar parameters' tip body,
/// then checked by the spatial rule (its `[Jx, Jy, Jz]` about every axis).
fn spatial_tip(
    table: toml::Value,
    origin: &str,
    text: Option<&str>,
) -> Result<crate::core::TipParams, ConfigError> {
    let mut with_tip = toml::Table::new();
    with_tip.insert("tip".into(), table);
    let tip = to_params_tip(&with_tip, origin, text)?;
    crate::core::spatial::check_spatial_tip(&tip).map_err(|source| ConfigError::Invalid {
        origin: origin.to_string(),
        source,
    })?;
    Ok(tip)
}

const ACCEPTED_SPATIAL_GRAVITY: &str =
    "three numbers [m/s^2] in the spatial model (x along the guide, y up, z out of the plane), \
     e.g. [0.0, -9.80665, 0.0]";

/// Removes `section.name` from the document and returns it.
fn take_key(doc: &mut toml::Table, section: &str, name: &str) -> Option<toml::Value> {
    doc.get_mut(section)?.as_table_mut()?.remove(name)
}

/// A TOML float or integer as `f64`.
fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// The spatial model's three components of `environment.gravity` (the
/// planar default `[0, -9.80665]` with z = 0 when absent); its x and y are
/// put back into the document for [`Params`]. Errs with what was found.
fn spatial_gravity(doc: &mut toml::Table) -> Result<[f64; 3], String> {
    let Some(value) = take_key(doc, "environment", "gravity") else {
        let planar = crate::core::EnvironmentParams::default().gravity;
        return Ok([planar[0], planar[1], 0.0]);
    };
    let found = || format!("found {}", quote_bounded(&value.to_string()));
    let array = value.as_array().ok_or_else(found)?;
    let numbers: Vec<f64> = array.iter().filter_map(number).collect();
    let [x, y, z] = numbers[..] else {
        return Err(found());
    };
    if array.len() != 3 {
        return Err(found());
    }
    let environment = doc
        .get_mut("environment")
        .and_then(|v| v.as_table_mut())
        .ok_or_else(found)?;
    environment.insert(
        "gravity".into(),
        toml::Value::Array(vec![toml::Value::Float(x), toml::Value::Float(y)]),
    );
    Ok([x, y, z])
}

/// The `[tip]` table of `doc` (a document holding only it) as
/// [`crate::core::TipParams`], its type errors named as [`to_params`]'.
fn to_params_tip(
    doc: &toml::Table,
    origin: &str,
    text: Option<&str>,
) -> Result<crate::core::TipParams, ConfigError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct OnlyTip {
        tip: crate::core::TipParams,
    }
    serde_path_to_error::deserialize(toml::Value::Table(doc.clone()))
        .map(|only: OnlyTip| only.tip)
        .map_err(|e| type_error_of(e, origin, text))
}

/// A deserialization error of a configuration document, naming the dotted
/// key, what was found and what is accepted, and with `text` the line.
fn type_error_of(
    e: serde_path_to_error::Error<toml::de::Error>,
    origin: &str,
    text: Option<&str>,
) -> ConfigError {
    let key = e.path().to_string();
    let message = quote_bounded(e.inner().message());
    if key.is_empty() || key == "." {
        return ConfigError::Schema {
            origin: origin.to_string(),
            message,
        };
    }
    DocumentOrigin { origin, text }.type_error(&key, message, accepted_for(&key))
}

/// `doc` as [`Params`]; a type error names the dotted key, what was found
/// and what is accepted, and with the file's `text` the line.
fn to_params(doc: &toml::Table, origin: &str, text: Option<&str>) -> Result<Params, ConfigError> {
    let params: Params = serde_path_to_error::deserialize(toml::Value::Table(doc.clone()))
        .map_err(|e| type_error_of(e, origin, text))?;
    params.validate().map_err(|source| ConfigError::Invalid {
        origin: origin.to_string(),
        source,
    })?;
    Ok(params)
}

/// The line (1-based) of `section.name` in the TOML `text`, if it is
/// written there as `name = ...` under `[section]`.
fn line_of_key(text: &str, key: &str) -> Option<usize> {
    let (section, name) = key.split_once('.')?;
    // A key inside an inline table or an array is reported at its parent.
    let name = name.split(['.', '[']).next()?;
    let mut current = "";
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(header) = line.strip_prefix('[') {
            current = header.trim_end_matches(']').trim();
        } else if current == section {
            if let Some((k, _)) = line.split_once('=') {
                if k.trim().trim_matches('"') == name {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

/// What a key accepts, for error messages.
fn accepted_for(key: &str) -> &'static str {
    let name = key.split('.').nth(1).unwrap_or("");
    match name {
        "at_full_length" => "\"release\" or \"hold\"",
        "transport" => "\"relative_to_grid\" or \"paper_literal\"",
        "mode" => "\"fixed\", \"prescribed\" or \"free\"",
        "elements" | "max_newton_iterations" => "a whole number, e.g. 24",
        "gravity" => {
            "two numbers [m/s^2], e.g. [0.0, -9.80665] (three with solver.model = \"spatial\")"
        }
        "model" => "\"planar\" (the default) or \"spatial\"",
        "inertia" => "three numbers [Jx, Jy, Jz] [kg m^2], e.g. [0.0, 0.0, 0.01]",
        "spin_up" => "a table { rate = W, time = T } (rad/s, s)",
        "min_time_step" => "a number [s], e.g. 1.0e-6",
        _ => "a number (without quotes), e.g. 1.0e7",
    }
}

/// `text` with any quoted value longer than `MAX_QUOTED_CHARS` (80 characters) cut.
pub fn quote_bounded(text: &str) -> String {
    if text.chars().count() <= 2 * MAX_QUOTED_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_QUOTED_CHARS).collect();
    format!("{head}... ({} characters in all)", text.chars().count())
}

/// Applies one `KEY=VALUE` override to the document.
fn apply_override(doc: &mut toml::Table, set: &str) -> Result<(), ConfigError> {
    let (key, value) = set
        .split_once('=')
        .ok_or_else(|| ConfigError::OverrideSyntax {
            arg: set.to_string(),
            reason: "no '='".into(),
        })?;
    let key = key.trim();
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() != 2 || parts.iter().any(|p| p.is_empty()) {
        return Err(ConfigError::OverrideSyntax {
            arg: set.to_string(),
            reason: "the key must be SECTION.NAME".into(),
        });
    }
    let value_text = value.trim();
    // Exactly one TOML value: text after it (a newline and another key)
    // would otherwise be dropped silently.
    let parsed: toml::Value = format!("v = {value_text}")
        .parse::<toml::Table>()
        .ok()
        .filter(|t| t.len() == 1)
        .and_then(|mut t| t.remove("v"))
        // A bare word is taken as a string: `at_full_length=hold`.
        .or_else(|| {
            value_text
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                .then(|| toml::Value::String(value_text.to_string()))
        })
        .ok_or_else(|| ConfigError::OverrideSyntax {
            arg: quote_bounded(set),
            reason: format!(
                "{} is not exactly one TOML value",
                quote_bounded(&format!("{value_text:?}"))
            ),
        })?;
    if !known_key(parts[0], parts[1]) {
        return Err(ConfigError::UnknownKey {
            key: key.to_string(),
            examples:
                "beam.axial_stiffness, deployment.speed, environment.gravity, solver.elements"
                    .into(),
        });
    }
    let section = doc
        .entry(parts[0].to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    match section {
        toml::Value::Table(t) => {
            t.insert(parts[1].to_string(), parsed);
            Ok(())
        }
        _ => Err(ConfigError::OverrideSyntax {
            arg: set.to_string(),
            reason: format!("`{}` is not a section", parts[0]),
        }),
    }
}

/// The keys a configuration may hold (those of [`Params`]); `solver.model`
/// and the spatial model's `[beam]` keys ([`SPATIAL_BEAM_KEYS`]) are known
/// besides.
pub const KNOWN_KEYS: &[(&str, &[&str])] = &[
    (
        "beam",
        &[
            "axial_stiffness",
            "shear_stiffness",
            "bending_stiffness",
            "mass_per_length",
            "rotary_inertia_per_length",
            "damping_time",
        ],
    ),
    (
        "deployment",
        &[
            "initial_length",
            "min_length",
            "max_length",
            "speed",
            "max_speed",
            "max_acceleration",
            "at_full_length",
        ],
    ),
    ("environment", &["gravity"]),
    (
        "solver",
        &[
            "elements",
            "time_step",
            "duration",
            "newton_tolerance",
            "max_newton_iterations",
            "energy_tolerance",
            "min_time_step",
            "transport",
            "high_frequency_dissipation",
        ],
    ),
    (
        "base",
        &[
            "mode",
            "hub_radius",
            "initial_rate",
            "max_rate",
            "max_angular_acceleration",
            "spin_up",
            "hub_inertia",
        ],
    ),
    ("tip", &["mass", "inertia"]),
];

/// Whether `SECTION.NAME` is a key of the configuration file (so that a
/// command that applies keys later, `sweep --vary`, refuses a typo at once).
pub fn is_known_key(dotted: &str) -> bool {
    dotted
        .split_once('.')
        .is_some_and(|(section, name)| known_key(section, name))
}

fn known_key(section: &str, name: &str) -> bool {
    KNOWN_KEYS
        .iter()
        .any(|(s, names)| *s == section && names.contains(&name))
        || (section, name) == ("solver", "model")
        || (section == "beam" && SPATIAL_BEAM_KEYS.contains(&name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn embedded_default_loads() {
        let c = load(None, &[]).unwrap();
        assert_eq!(c.params.solver.elements, 24);
        // config/default.toml itself (include_str!): zeta_1 = 0.5 %.
        assert_eq!(c.params.beam.damping_time, 2.2e-3);
        // The effective text parses back to the same parameters.
        let again = from_toml_str(&c.toml_text, "roundtrip", &[]).unwrap();
        assert_eq!(again.params, c.params);
    }

    #[test]
    fn every_shipped_config_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
        let (mut count, mut spatial) = (0, 0);
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                // Each file in its model (a spatial one is named
                // `spatial-*`), `load` and `load_model` agreeing, and a
                // simulation made of it.
                let name = p.file_name().unwrap().to_string_lossy().to_string();
                let (c, model) = load_model(Some(&p), &[]).unwrap_or_else(|e| panic!("{e}"));
                let loaded = load(Some(&p), &[]).unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(
                    (&loaded.params, &loaded.model),
                    (&c.params, &model),
                    "{name}"
                );
                let sim = c.simulation().unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(sim.is_spatial(), name.starts_with("spatial-"), "{name}");
                if let Model::Spatial(s) = model {
                    assert_eq!(&s.gravity[..2], &c.params.environment.gravity[..], "{name}");
                    spatial += 1;
                }
                // The paper's beam is undamped.
                if name.starts_with("paper-") {
                    assert_eq!(c.params.beam.damping_time, 0.0, "{}", p.display());
                }
                count += 1;
            }
        }
        assert!(count >= 5);
        assert!(spatial >= 2, "{spatial} spatial examples");
    }

    /// A configuration without `beam.damping_time` (one stored in a
    /// recording made before the key existed) loads undamped, and the key
    /// can be set.
    #[test]
    fn damping_time_defaults_to_zero_and_can_be_set() {
        let mut doc: toml::Table = toml::from_str(DEFAULT_TOML).unwrap();
        doc["beam"].as_table_mut().unwrap().remove("damping_time");
        let text = toml::to_string(&doc).unwrap();
        let c = from_toml_str(&text, "old", &[]).unwrap();
        assert_eq!(c.params.beam.damping_time, 0.0);
        let c = from_toml_str(&text, "old", &sets(&["beam.damping_time=1e-3"])).unwrap();
        assert_eq!(c.params.beam.damping_time, 1e-3);
        let e = from_toml_str(&text, "old", &sets(&["beam.damping_time=-1"])).unwrap_err();
        assert!(e.to_string().contains("beam.damping_time"), "{e}");
    }

    const SPATIAL_SETS: [&str; 7] = [
        "solver.model=spatial",
        "beam.lateral_bending_stiffness=4.0",
        "beam.lateral_shear_stiffness=3.2e6",
        "beam.torsional_stiffness=0.05",
        "beam.lateral_rotary_inertia_per_length=1e-7",
        "beam.polar_inertia_per_length=2e-7",
        "environment.gravity=[0.5, -9.8, 1.5]",
    ];

    /// A spatial configuration loads its keys; the planar parameters get x
    /// and y of the three-component gravity; `from_toml_str` gives the same
    /// model.
    #[test]
    fn spatial_model_keys_load_in_either_loader() {
        let (c, model) = from_toml_str_model(DEFAULT_TOML, "d", &sets(&SPATIAL_SETS)).unwrap();
        let Model::Spatial(s) = model else {
            panic!("{model:?}")
        };
        assert_eq!(s.gravity, [0.5, -9.8, 1.5]);
        assert_eq!(c.params.environment.gravity, [0.5, -9.8]);
        assert_eq!(s.beam.torsional_stiffness, 0.05);
        assert_eq!(s.beam.polar_inertia_per_length, 2e-7);
        // The effective text loads back to the same model.
        let again = from_toml_str_model(&c.toml_text, "again", &[]).unwrap();
        assert_eq!(again.1, Model::Spatial(s));
        assert_eq!(again.0.params, c.params);
        let c = from_toml_str(DEFAULT_TOML, "d", &sets(&SPATIAL_SETS)).unwrap();
        assert_eq!(c.model, Model::Spatial(s));
        // "planar" said out loud is the default.
        let planar = from_toml_str(DEFAULT_TOML, "d", &sets(&["solver.model=planar"])).unwrap();
        assert_eq!(planar.params, load(None, &[]).unwrap().params);
    }

    /// Each spatial key is required by name in the spatial model and refused
    /// by name in the planar one; gravity needs three components there.
    #[test]
    fn spatial_keys_are_required_by_name_in_the_spatial_model_and_refused_in_the_planar() {
        for (i, name) in SPATIAL_BEAM_KEYS.iter().enumerate() {
            let mut without = SPATIAL_SETS.to_vec();
            without.remove(1 + i);
            let e = from_toml_str_model(DEFAULT_TOML, "d", &sets(&without)).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("`beam.{name}`")) && msg.contains("missing"),
                "{msg}"
            );
            let e = from_toml_str(DEFAULT_TOML, "d", &sets(&[SPATIAL_SETS[1 + i]])).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("`beam.{name}`")) && msg.contains("spatial model only"),
                "{msg}"
            );
            let mut negative = SPATIAL_SETS.to_vec();
            let bad = format!("beam.{name}=-1.0");
            negative.push(&bad);
            let e = from_toml_str_model(DEFAULT_TOML, "d", &sets(&negative)).unwrap_err();
            assert!(e.to_string().contains(&format!("beam.{name}")), "{e}");
        }
        let mut two = SPATIAL_SETS.to_vec();
        two.push("environment.gravity=[0.0, -9.8]");
        let e = from_toml_str_model(DEFAULT_TOML, "d", &sets(&two)).unwrap_err();
        assert!(
            e.to_string()
                .contains("`environment.gravity`: found [0.0, -9.8]"),
            "{e}"
        );
        let e = from_toml_str(
            DEFAULT_TOML,
            "d",
            &sets(&["environment.gravity=[0.0, -9.8, 1.0]"]),
        )
        .unwrap_err();
        assert!(e.to_string().contains("environment.gravity"), "{e}");
        let e = from_toml_str_model(DEFAULT_TOML, "d", &sets(&["solver.model=3d"])).unwrap_err();
        assert!(
            e.to_string()
                .contains("`solver.model`: unknown model \"3d\""),
            "{e}"
        );
    }

    #[test]
    fn known_keys_cover_params() {
        // Every key of a serialized Params is listed in KNOWN_KEYS and back:
        // the default with every optional solver key, and the two hub
        // configurations (a fixed base is not written out; `spin_up` and
        // `hub_inertia` belong to different modes).
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
        let mut seen = std::collections::BTreeSet::new();
        for c in [
            load(
                None,
                &sets(&[
                    "solver.min_time_step=1e-6",
                    "solver.high_frequency_dissipation=0.1",
                ]),
            )
            .unwrap(),
            load(Some(&dir.join("spin-up.toml")), &[]).unwrap(),
            load(Some(&dir.join("spinning-deploy.toml")), &[]).unwrap(),
            load(Some(&dir.join("tip-magnetometer.toml")), &[]).unwrap(),
        ] {
            let text = toml::to_string(&c.params).unwrap();
            let doc: toml::Table = toml::from_str(&text).unwrap();
            for (section, v) in &doc {
                for name in v.as_table().unwrap().keys() {
                    assert!(known_key(section, name), "{section}.{name}");
                    seen.insert(format!("{section}.{name}"));
                }
            }
        }
        let listed: usize = KNOWN_KEYS.iter().map(|(_, k)| k.len()).sum();
        assert_eq!(seen.len(), listed, "{seen:?}");
    }

    #[test]
    fn overrides_apply_and_validate() {
        let c = load(
            None,
            &sets(&[
                "beam.axial_stiffness=900",
                "deployment.at_full_length=release",
                "environment.gravity=[0.0, -1.0]",
                "solver.elements=8",
            ]),
        )
        .unwrap();
        assert_eq!(c.params.beam.axial_stiffness, 900.0);
        assert_eq!(c.params.solver.elements, 8);
        assert_eq!(c.params.environment.gravity, [0.0, -1.0]);
        let e = load(None, &sets(&["beam.axial_stiffness=-1"])).unwrap_err();
        assert!(e.to_string().contains("beam.axial_stiffness"), "{e}");
        assert!(e.to_string().contains("> 0"), "{e}");
        let e = load(None, &sets(&["beam.stiffness=1"])).unwrap_err();
        assert!(e.to_string().contains("beam.stiffness"), "{e}");
        let e = load(None, &sets(&["solver.elements=0"])).unwrap_err();
        assert!(e.to_string().contains("solver.elements"), "{e}");
        let e = load(None, &sets(&["deployment.initial_length=2.0"])).unwrap_err();
        assert!(e.to_string().contains("deployment.initial_length"), "{e}");
        let e = load(None, &sets(&["noequals"])).unwrap_err();
        assert!(matches!(e, ConfigError::OverrideSyntax { .. }));
        let e = load(None, &sets(&["deployment.at_full_length=sideways"])).unwrap_err();
        assert!(e.to_string().contains("release"), "{e}");
    }

    /// `[tip]`: absent means no body and is not written out; the keys load
    /// from a file and by `--set`; bad values are refused naming the file
    /// and the key; the spatial model takes `Jx`, `Jy` too.
    #[test]
    fn tip_body_keys_load_and_bad_values_are_refused_by_name() {
        let plain = load(None, &[]).unwrap();
        assert_eq!(plain.params.tip, None);
        assert!(!plain.toml_text.contains("[tip]"), "{}", plain.toml_text);
        let c = load(
            None,
            &sets(&["tip.mass=0.3", "tip.inertia=[0.0, 0.0, 2e-4]"]),
        )
        .unwrap();
        let tip = c.params.tip.unwrap();
        assert_eq!((tip.mass, tip.inertia), (0.3, [0.0, 0.0, 2e-4]));
        // A point mass by default; the effective text loads back.
        let c = load(None, &sets(&["tip.mass=0.3"])).unwrap();
        assert_eq!(c.params.tip.unwrap().inertia, [0.0; 3]);
        let again = from_toml_str(&c.toml_text, "again", &[]).unwrap();
        assert_eq!(again.params, c.params);
        let file = |table: &str| format!("{DEFAULT_TOML}\n[tip]\n{table}\n");
        for (table, key, says) in [
            ("mass = -0.1", "tip.mass", ">= 0"),
            (
                "mass = 0.1\ninertia = [0.0, 1e-3, 1e-3]",
                "tip.inertia",
                "Jx and Jy",
            ),
            (
                "mass = 0.1\ninertia = [0.0, 0.0, -1e-3]",
                "tip.inertia",
                "Jz",
            ),
            (
                "mass = 0.1\ninertia = [0.0, 1e-3]",
                "tip.inertia",
                "[Jx, Jy, Jz]",
            ),
            ("mass = \"heavy\"", "tip.mass", "a number"),
            ("inertia = [0.0, 0.0, 1e-3]", "tip", "mass"),
            ("mass = 0.1\ncentre = 2.0", "tip", "centre"),
        ] {
            let e = from_toml_str(&file(table), "boom.toml", &[]).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("boom.toml") && msg.contains(key) && msg.contains(says),
                "{table}: {msg}"
            );
        }
        let e = load(
            None,
            &sets(&["tip.mass=1", "solver.transport=paper_literal"]),
        )
        .unwrap_err();
        assert!(e.to_string().contains("tip.mass"), "{e}");
        // The spatial model takes Jx and Jy, and refuses what is not a
        // finite number >= 0 by name.
        let mut spatial = SPATIAL_SETS.to_vec();
        spatial.extend(["tip.mass=0.1", "tip.inertia=[1e-4, 2e-4, 3e-4]"]);
        let c = from_toml_str(DEFAULT_TOML, "d", &sets(&spatial)).unwrap();
        let tip = c.params.tip.unwrap();
        assert_eq!((tip.mass, tip.inertia), (0.1, [1e-4, 2e-4, 3e-4]));
        let again = from_toml_str(&c.toml_text, "again", &[]).unwrap();
        assert_eq!((again.params, again.model), (c.params, c.model));
        for (set, key) in [
            ("tip.inertia=[-1e-4, 0.0, 0.0]", "tip.inertia"),
            ("tip.mass=-1.0", "tip.mass"),
            ("tip.mass=\"heavy\"", "tip.mass"),
        ] {
            let mut bad = spatial.clone();
            bad.push(set);
            let e = from_toml_str(DEFAULT_TOML, "d", &sets(&bad)).unwrap_err();
            assert!(e.to_string().contains(key), "{set}: {e}");
        }
    }

    #[test]
    fn unknown_key_in_file_is_named() {
        let text = DEFAULT_TOML.replace("[beam]", "[beam]\nstiffnes = 3.0");
        let e = from_toml_str(&text, "my.toml", &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("my.toml") && msg.contains("stiffnes"), "{msg}");
    }

    #[test]
    fn zero_or_negative_values_are_refused() {
        for key in [
            "beam.axial_stiffness",
            "beam.shear_stiffness",
            "beam.bending_stiffness",
            "beam.mass_per_length",
            "beam.rotary_inertia_per_length",
            "deployment.max_length",
            "solver.time_step",
        ] {
            for v in ["0", "-2.5"] {
                let e = load(None, &sets(&[&format!("{key}={v}")])).unwrap_err();
                assert!(e.to_string().contains(key), "{key}={v}: {e}");
            }
        }
        let e = load(None, &sets(&["solver.time_step=nan"])).unwrap_err();
        assert!(e.to_string().contains("solver.time_step"), "{e}");
    }
    /// Hardening (issue 12): a configuration file beyond MAX_CONFIG_BYTES
    /// (`--config /dev/zero`) is refused without reading it all, and a
    /// directory is named as such.
    #[test]
    fn config_from_dev_zero_is_refused_by_size() {
        let e = load(Some(Path::new("/dev/zero")), &[]).unwrap_err();
        assert!(matches!(e, ConfigError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("/dev/zero"), "{e}");
        let e = load(Some(Path::new(env!("CARGO_MANIFEST_DIR"))), &[]).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
    }

    /// Hardening: `--set $'solver.duration=0.2\nelements=-5'` used to apply
    /// the first value and drop the rest silently.
    #[test]
    fn set_with_a_newline_is_refused() {
        let e = load(None, &sets(&["solver.duration=0.2\nelements=-5"])).unwrap_err();
        assert!(matches!(e, ConfigError::OverrideSyntax { .. }), "{e}");
        assert!(e.to_string().contains("exactly one TOML value"), "{e}");
    }

    /// Hardening: a type error names the dotted key, the line in the file
    /// and what is accepted, in the file and in an override.
    #[test]
    fn type_errors_name_key_line_and_accepted() {
        let text = DEFAULT_TOML.replace("axial_stiffness = 1.0e7", "axial_stiffness = \"1e7\"");
        let line = text
            .lines()
            .position(|l| l.starts_with("axial_stiffness"))
            .unwrap()
            + 1;
        let e = from_toml_str(&text, "my.toml", &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("my.toml")
                && e.contains(&format!("line {line}"))
                && e.contains("`beam.axial_stiffness`")
                && e.contains("a number"),
            "{e}"
        );
        let text = DEFAULT_TOML.replace("at_full_length = \"hold\"", "at_full_length = 1");
        let e = from_toml_str(&text, "my.toml", &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`deployment.at_full_length`") && e.contains("\"release\" or \"hold\""),
            "{e}"
        );
        let e = load(None, &sets(&["solver.elements=2.5"]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`solver.elements`") && e.contains("whole number"),
            "{e}"
        );
    }

    /// Hardening: a 50 MB string in a configuration is not echoed in full.
    #[test]
    fn a_huge_value_is_not_echoed_in_full() {
        let huge = "x".repeat(50_000_000);
        let text = DEFAULT_TOML.replace(
            "axial_stiffness = 1.0e7",
            &format!("axial_stiffness = \"{huge}\""),
        );
        let e = from_toml_str(&text, "my.toml", &[])
            .unwrap_err()
            .to_string();
        assert!(
            e.len() < 1000 && e.contains("characters in all"),
            "{} bytes",
            e.len()
        );
        let e = load(None, &[format!("beam.axial_stiffness={huge}")])
            .unwrap_err()
            .to_string();
        assert!(e.len() < 1000, "{} bytes", e.len());
    }

    /// Hardening: 1e308 is quoted as 1e308, not as 309 digits.
    #[test]
    fn large_values_are_quoted_short() {
        let e = load(None, &sets(&["deployment.min_length=1e308"]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("1e308") && e.len() < 300, "{e}");
    }
}
