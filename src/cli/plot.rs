//! `boomsim plot a.mcap [b.mcap ...] --out FILE.svg|.png [--kind ...]`.
//!
//! The figures of Downer & Park's paper, from recordings:
//! * `orbit`: the tip path (x_tip/L, y_tip/L), normalized by the full
//!   length L (`deployment.max_length` of the stored configuration), as in
//!   Figs. 5 and 8; a spatial run (`solver.model = "spatial"`) adds a
//!   second view below, (x_tip/L, z_tip/L): the path seen along -y;
//! * `snapshots`: the beam shape (node positions of `/boom/shape`) at a
//!   fixed interval of simulated time, as in Figs. 6, 7 and 9;
//! * `tip`: the tip deflection y_tip against time, as in Fig. 10;
//! * `hub`: the hub rate against time (a turning base, `[base]`): the
//!   spin-up manoeuvre, or a free hub spun down by the deploying boom.
//!
//! Several files give one curve (colour) each, so that runs at different
//! deployment speeds can be compared. The orbit plot also draws, in black,
//! the static deflection of the fully deployed cantilever under gravity
//! (the paper's reference curve), re-solved from each file's stored
//! configuration with the core's static solver of its model (once per
//! distinct configuration of beam, length, mesh and gravity).
//!
//! Recordings are read as streams ([`TopicStream`]), one message at a time,
//! and every curve goes through a [`Decimated`] series: up to
//! [`MAX_BUCKETS_PER_SERIES`] samples are kept as they are; beyond, the
//! samples are grouped into at most that many buckets of consecutive
//! samples, and each bucket keeps its first and last sample and those
//! where x and where y are smallest and largest, in sample order. A curve
//! therefore keeps its extent and every spike (a one-sample excursion is
//! an extreme of its bucket) in at most 6 points per bucket, which is the
//! min/max-per-pixel-column rule at a bucket or so per column, and a
//! day-long recording plots in bounded memory. (`snapshots` reads a file
//! twice: the first pass finds the time span that fixes the interval.)

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use boomsim::core::spatial::{solve_spatial_static, Model, SpatialStaticProblem};
use boomsim::core::{solve_static, Params, StaticProblem};
use boomsim::record::{topic_names, ReadError, Recording, TopicStream};
use boomsim::run::StoredConfigError;
use boomsim::wire::{BoomState, NavPath, PoseStamped, RosMessage};

/// The largest image side [px]: a 16384 x 16384 bitmap is 805 MB; the
/// plotting backend fails beyond a few GB.
pub const MAX_PLOT_SIDE: u32 = 16_384;

/// The most shapes `--kind snapshots` draws: more are not readable.
pub const MAX_SNAPSHOTS: usize = 500;

/// The most buckets of consecutive samples a plotted series is reduced to
/// (see the module docs): each keeps at most 6 points, so a series has at
/// most 24576 points, about 400 kB, whatever the length of the recording.
/// 4096 buckets are 4 per pixel column of the default 1000 px width, and
/// still one per 4 columns at the largest canvas (`MAX_PLOT_SIDE`), where
/// the extremes kept per bucket still show every spike.
pub const MAX_BUCKETS_PER_SERIES: usize = 4096;

/// The static reference shape is solved with at most this many elements
/// (the recording's own count if smaller): at 1024 elements its error is
/// below 1e-6 of the length, far below a line's width.
pub const MAX_STATIC_ELEMENTS: usize = 1024;

/// Which figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum PlotKind {
    /// Tip orbit normalized by the full length (paper Figs. 5, 8).
    #[default]
    Orbit,
    /// Beam shapes at a fixed interval of simulated time (Figs. 6, 7, 9).
    Snapshots,
    /// Tip deflection versus time (Fig. 10).
    Tip,
    /// Hub rate versus time (a turning base).
    Hub,
}

/// Arguments of `plot`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct PlotArgs {
    /// One or more recordings; each is one curve.
    #[arg(required = true, value_name = "FILE.mcap")]
    pub files: Vec<PathBuf>,
    /// Output image; the extension picks the format: .svg or .png.
    #[arg(long, short, value_name = "FILE.svg|FILE.png")]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value_t = PlotKind::Orbit)]
    pub kind: PlotKind,
    /// Interval between snapshots [s of simulated time] (`--kind
    /// snapshots`); default: a tenth of the longest run.
    #[arg(long, value_name = "SECONDS")]
    pub interval: Option<f64>,
    /// Image width [px], 16 to 16384 (MAX_PLOT_SIDE).
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(16..=MAX_PLOT_SIDE as i64))]
    pub width: u32,
    /// Image height [px], 16 to 16384 (MAX_PLOT_SIDE).
    #[arg(long, default_value_t = 750, value_parser = clap::value_parser!(u32).range(16..=MAX_PLOT_SIDE as i64))]
    pub height: u32,
}

/// A plot that cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("output `{}`: unknown image format; use a name ending in .svg or .png", path.display())]
    OutFormat { path: PathBuf },
    #[error("cannot write output `{}`: {source}", path.display())]
    OutWrite {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("`{}`: {what}", path.display())]
    Data { path: PathBuf, what: String },
    #[error("--interval {value} is not accepted: a finite number > 0 of seconds")]
    Interval { value: f64 },
    #[error(
        "--interval {value} s would draw {count:e} shapes over {longest} s: at most \
         {MAX_SNAPSHOTS} (MAX_SNAPSHOTS) are drawn; give --interval {min} or more"
    )]
    TooManySnapshots {
        value: f64,
        count: f64,
        longest: f64,
        min: f64,
    },
    #[error("no TrueType font found to lay out the text of the plot (tried {tried}); set BOOMSIM_FONT=/path/to/font.ttf or install fonts-dejavu-core")]
    NoFont { tried: String },
    #[error("drawing `{}`: {reason}", path.display())]
    Draw { path: PathBuf, reason: String },
    #[error("--out `{}` is also an input recording; give another output name (nothing was written)", path.display())]
    OutIsInput { path: PathBuf },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

fn format_of(path: &Path) -> Result<Format, PlotError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => Err(PlotError::OutFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// One drawn curve.
#[derive(Debug, Clone, PartialEq)]
struct Series {
    label: Option<String>,
    /// Index into the run palette; `None` is the black reference style.
    color: Option<usize>,
    points: Vec<(f64, f64)>,
}

/// A sample of a series with its index in the series.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Indexed {
    index: u64,
    point: (f64, f64),
}

/// Consecutive samples of a series, by their extremes (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bucket {
    samples: u64,
    first: Indexed,
    last: Indexed,
    min_x: Indexed,
    max_x: Indexed,
    min_y: Indexed,
    max_y: Indexed,
}

impl Bucket {
    fn new(s: Indexed) -> Bucket {
        Bucket {
            samples: 1,
            first: s,
            last: s,
            min_x: s,
            max_x: s,
            min_y: s,
            max_y: s,
        }
    }

    /// `self` followed by `next` (later samples).
    fn merge(mut self, next: &Bucket) -> Bucket {
        self.samples += next.samples;
        self.last = next.last;
        // Ties keep the earlier sample.
        if next.min_x.point.0 < self.min_x.point.0 {
            self.min_x = next.min_x;
        }
        if next.max_x.point.0 > self.max_x.point.0 {
            self.max_x = next.max_x;
        }
        if next.min_y.point.1 < self.min_y.point.1 {
            self.min_y = next.min_y;
        }
        if next.max_y.point.1 > self.max_y.point.1 {
            self.max_y = next.max_y;
        }
        self
    }

    /// The distinct kept samples, in sample order.
    fn points(&self, out: &mut Vec<(f64, f64)>) {
        let mut kept = [
            self.first, self.min_x, self.max_x, self.min_y, self.max_y, self.last,
        ];
        kept.sort_by_key(|s| s.index);
        let mut previous = None;
        for s in kept {
            if previous != Some(s.index) {
                out.push(s.point);
                previous = Some(s.index);
            }
        }
    }
}

/// A series reduced as it streams in to at most
/// [`MAX_BUCKETS_PER_SERIES`] buckets of consecutive samples, each of
/// `per_bucket` samples (a power of two, doubled by merging neighbours
/// whenever the buckets are full).
#[derive(Debug, Clone, Default)]
struct Decimated {
    buckets: Vec<Bucket>,
    per_bucket: u64,
    samples: u64,
}

impl Decimated {
    fn push(&mut self, point: (f64, f64)) {
        let s = Indexed {
            index: self.samples,
            point,
        };
        self.samples += 1;
        self.per_bucket = self.per_bucket.max(1);
        if let Some(last) = self.buckets.last_mut() {
            if last.samples < self.per_bucket {
                *last = last.merge(&Bucket::new(s));
                return;
            }
        }
        if self.buckets.len() == MAX_BUCKETS_PER_SERIES {
            self.buckets = self
                .buckets
                .chunks(2)
                .map(|pair| match pair {
                    [a, b] => a.merge(b),
                    [a] => *a,
                    _ => unreachable!("chunks(2) of a non-empty vector"),
                })
                .collect();
            self.per_bucket *= 2;
        }
        self.buckets.push(Bucket::new(s));
    }

    /// The points to draw: every sample while there are at most
    /// [`MAX_BUCKETS_PER_SERIES`], else the kept extremes of each bucket.
    fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(self.buckets.len());
        for b in &self.buckets {
            b.points(&mut out);
        }
        out
    }

    /// [`Decimated::points`] scaled by `sx`, `sy` (> 0).
    fn scaled(&self, sx: f64, sy: f64) -> Vec<(f64, f64)> {
        self.points()
            .into_iter()
            .map(|(x, y)| (x * sx, y * sy))
            .collect()
    }
}

/// Streams the messages of `topic` of `path` (at least one is required)
/// through `each`; returns what else was read (metadata, counts), after
/// printing a damage warning if `warn`.
fn stream_topic<T: RosMessage>(
    path: &Path,
    topic: &str,
    warn: bool,
    mut each: impl FnMut(T),
) -> Result<Recording, PlotError> {
    let mut stream = TopicStream::<T, _>::open(path, topic)?.nonempty();
    for item in stream.by_ref() {
        let (_, msg) = item?;
        each(msg);
    }
    let rec = stream.finish()?;
    if warn {
        if let Some(d) = &rec.damage {
            super::note!("warning: {}: {d}", path.display());
        }
    }
    Ok(rec)
}

/// What to draw: axes labels with units and the curves.
#[derive(Debug, Clone, PartialEq)]
struct Figure {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    /// Same scale on both axes (shapes and orbits).
    equal_aspect: bool,
}

fn run_label(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// The stored configuration of a run, if it has a valid one (an invalid
/// one is warned of; a run without one is plotted from its states).
fn stored_config(rec: &Recording) -> Option<boomsim::config::LoadedConfig> {
    match boomsim::run::stored_config(rec, &[]) {
        Ok(c) => Some(c),
        Err(StoredConfigError::Missing(_)) => None,
        Err(StoredConfigError::Invalid(e)) => {
            super::note!("warning: {e}");
            None
        }
    }
}

/// Full length L [m]: `deployment.max_length` of the stored config, else
/// the longest deployed length recorded (the states streamed for it).
fn full_length(rec: &Recording, params: Option<&Params>) -> Result<f64, PlotError> {
    if let Some(p) = params {
        return Ok(p.deployment.max_length);
    }
    let mut l = f64::NAN;
    stream_topic::<BoomState>(&rec.path, topic_names::STATE, false, |s| {
        l = l.max(s.deployed_length)
    })?;
    if l.is_finite() && l > 0.0 {
        Ok(l)
    } else {
        Err(PlotError::Data {
            path: rec.path.clone(),
            what: "no full length: neither deployment.max_length in the stored configuration nor a positive deployed length on /boom/state".into(),
        })
    }
}

/// The static reference problem of a run, in its model: its full-length
/// cantilever, with at most [`MAX_STATIC_ELEMENTS`] elements (a stored
/// configuration of a million elements made `plot` run for ever).
#[derive(Debug, Clone, PartialEq)]
enum Reference {
    Planar(StaticProblem),
    Spatial(SpatialStaticProblem),
}

impl Reference {
    fn of(params: &Params, model: &Model) -> Reference {
        match model {
            Model::Planar => {
                let mut problem = StaticProblem::full_length(params);
                problem.elements = problem.elements.min(MAX_STATIC_ELEMENTS);
                Reference::Planar(problem)
            }
            Model::Spatial(spatial) => {
                let mut problem = SpatialStaticProblem::full_length(params, spatial);
                problem.elements = problem.elements.min(MAX_STATIC_ELEMENTS);
                Reference::Spatial(problem)
            }
        }
    }

    fn elements(&self) -> usize {
        match self {
            Reference::Planar(p) => p.elements,
            Reference::Spatial(p) => p.elements,
        }
    }

    /// The solved shape's length [m] and node positions [m] (z = 0 in the
    /// planar model).
    fn solve(&self) -> Result<(f64, Vec<[f64; 3]>), String> {
        match self {
            Reference::Planar(p) => solve_static(p)
                .map(|sol| {
                    (
                        sol.length,
                        sol.nodes.iter().map(|n| [n.x, n.y, 0.0]).collect(),
                    )
                })
                .map_err(|e| e.to_string()),
            Reference::Spatial(p) => solve_spatial_static(p)
                .map(|sol| (sol.length, sol.nodes.iter().map(|n| n.position).collect()))
                .map_err(|e| e.to_string()),
        }
    }
}

/// One run's tip path, as seen from +z (x-y) and from -y (x-z), and
/// whether it leaves the plane.
#[derive(Debug, Default)]
struct TipPath {
    top: Decimated,
    side: Decimated,
    out_of_plane: bool,
}

/// The static shapes of `statics` normalized by their length, in black,
/// as seen in the x-y and the x-z views.
fn static_shapes(statics: &[Reference]) -> (Vec<Series>, Vec<Series>) {
    let (mut top, mut side) = (Vec::new(), Vec::new());
    let several = statics.len() > 1;
    for problem in statics {
        match problem.solve() {
            Ok((length, nodes)) => {
                let label = Some(if several {
                    format!("static shape, L = {length} m")
                } else {
                    "static shape at full length".to_string()
                });
                let series = |k: usize| Series {
                    label: label.clone(),
                    color: None,
                    points: nodes
                        .iter()
                        .map(|r| (r[0] / length, r[k] / length))
                        .collect(),
                };
                top.push(series(1));
                side.push(series(2));
            }
            Err(e) => super::note!("warning: no static shape for comparison: {e}"),
        }
    }
    (top, side)
}

/// The orbit figure: one panel (x-y) for planar runs; two (x-y above
/// x-z) as soon as one run is spatial (its stored `solver.model`, or,
/// without a stored configuration, a tip that leaves the plane).
fn orbit_figures(files: &[PathBuf]) -> Result<Vec<Figure>, PlotError> {
    let (mut top, mut side) = (Vec::new(), Vec::new());
    let mut any_spatial = false;
    let mut statics: Vec<Reference> = Vec::new();
    for (i, f) in files.iter().enumerate() {
        // Decimated before the normalization: the extremes of a bucket are
        // the same after a division by L > 0.
        let mut tip = TipPath::default();
        let rec = stream_topic::<PoseStamped>(f, topic_names::TIP_POSE, true, |p| {
            let r = p.pose.position;
            tip.top.push((r.x, r.y));
            tip.side.push((r.x, r.z));
            tip.out_of_plane |= r.z != 0.0;
        })?;
        let config = stored_config(&rec);
        any_spatial |= match &config {
            Some(c) => matches!(c.model, Model::Spatial(_)),
            None => tip.out_of_plane,
        };
        let l = full_length(&rec, config.as_ref().map(|c| &c.params))?;
        let label = Some(format!("{} (L = {l} m)", run_label(f)));
        let series = |points: &Decimated, label: Option<String>| Series {
            label,
            color: Some(i),
            points: points.scaled(1.0 / l, 1.0 / l),
        };
        top.push(series(&tip.top, label.clone()));
        side.push(series(&tip.side, label));
        match config {
            // A turning hub has no static reference shape to compare with.
            Some(c) if c.params.base.mode != boomsim::core::BaseMode::Fixed => {}
            Some(c) => {
                let problem = Reference::of(&c.params, &c.model);
                if problem.elements() < c.params.solver.elements {
                    super::note!(
                        "note: {}: the static shape for comparison is solved with \
                         {MAX_STATIC_ELEMENTS} elements (MAX_STATIC_ELEMENTS), not the run's {}",
                        f.display(),
                        c.params.solver.elements
                    );
                }
                if !statics.contains(&problem) {
                    statics.push(problem);
                }
            }
            None => super::note!(
                "warning: {}: no stored configuration, so no static shape for comparison",
                f.display()
            ),
        }
    }
    let (top_shapes, side_shapes) = static_shapes(&statics);
    top.extend(top_shapes);
    side.extend(side_shapes);
    let figure = |title: &str, y_label: &str, series| Figure {
        title: title.into(),
        x_label: "x_tip / L [-]".into(),
        y_label: y_label.into(),
        series,
        equal_aspect: true,
    };
    Ok(if any_spatial {
        vec![
            figure("Tip orbit, x-y view", "y_tip / L [-]", top),
            figure("Tip orbit, x-z view", "z_tip / L [-]", side),
        ]
    } else {
        vec![figure("Tip orbit", "y_tip / L [-]", top)]
    })
}

fn tip_figure(files: &[PathBuf]) -> Result<Figure, PlotError> {
    time_series_figure::<PoseStamped>(
        files,
        topic_names::TIP_POSE,
        |p| (p.header.stamp.to_seconds(), p.pose.position.y),
        "Tip deflection",
        "tip deflection y_tip [m]",
    )
}

fn hub_figure(files: &[PathBuf]) -> Result<Figure, PlotError> {
    time_series_figure::<BoomState>(
        files,
        topic_names::STATE,
        |s| (s.header.stamp.to_seconds(), s.hub_rate),
        "Hub rate",
        "hub rate [rad/s]",
    )
}

/// One quantity of `topic` against time, one decimated series per file.
fn time_series_figure<T: RosMessage>(
    files: &[PathBuf],
    topic: &str,
    point: impl Fn(&T) -> (f64, f64),
    title: &str,
    y_label: &str,
) -> Result<Figure, PlotError> {
    let mut series = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let mut values = Decimated::default();
        stream_topic::<T>(f, topic, true, |m| values.push(point(&m)))?;
        series.push(Series {
            label: Some(run_label(f)),
            color: Some(i),
            points: values.points(),
        });
    }
    Ok(Figure {
        title: title.into(),
        x_label: "time t [s]".into(),
        y_label: y_label.into(),
        series,
        equal_aspect: false,
    })
}

fn snapshots_figure(files: &[PathBuf], interval: Option<f64>) -> Result<Figure, PlotError> {
    if let Some(dt) = interval {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlotError::Interval { value: dt });
        }
    }
    // First pass: the time span of the shapes, which fixes the interval.
    let mut longest: f64 = 0.0;
    for f in files {
        stream_topic::<NavPath>(f, topic_names::SHAPE, true, |s| {
            longest = longest.max(s.header.stamp.to_seconds())
        })?;
    }
    let dt = interval.unwrap_or(if longest > 0.0 { longest / 10.0 } else { 1.0 });
    let count = (longest / dt).floor() + 1.0;
    if count > MAX_SNAPSHOTS as f64 {
        return Err(PlotError::TooManySnapshots {
            value: dt,
            count,
            longest,
            min: longest / (MAX_SNAPSHOTS - 1) as f64,
        });
    }
    // Second pass: the shapes at the interval, each decimated (a mesh of
    // up to 10^6 elements).
    let mut series = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let mut next = 0.0;
        let mut first = true;
        stream_topic::<NavPath>(f, topic_names::SHAPE, false, |shape| {
            let t = shape.header.stamp.to_seconds();
            // First shape at or after each multiple of dt (relative slack
            // for round-off in t = n h).
            if t + 1e-9 * dt < next {
                return;
            }
            while next <= t + 1e-9 * dt {
                next += dt;
            }
            let mut points = Decimated::default();
            for p in &shape.poses {
                points.push((p.pose.position.x, p.pose.position.y));
            }
            series.push(Series {
                label: first.then(|| run_label(f)),
                color: Some(i),
                points: points.points(),
            });
            first = false;
        })?;
    }
    Ok(Figure {
        title: format!("Beam shape every {dt} s"),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series,
        equal_aspect: true,
    })
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn bounds(fig: &Figure, width: u32, height: u32) -> ((f64, f64), (f64, f64)) {
    let pts = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let widen = |a: f64, b: f64| {
        let span = b - a;
        let pad = if span > 0.0 {
            0.05 * span
        } else {
            a.abs().max(1.0) * 0.05
        };
        (a - pad, b + pad)
    };
    let ((mut x0, mut x1), (mut y0, mut y1)) = (widen(x0, x1), widen(y0, y1));
    if fig.equal_aspect {
        // Plot area is roughly the image less margins; match data units
        // per pixel on both axes by growing the shorter span.
        let (pw, ph) = (
            f64::from(width.saturating_sub(120).max(1)),
            f64::from(height.saturating_sub(110).max(1)),
        );
        let (sx, sy) = ((x1 - x0) / pw, (y1 - y0) / ph);
        if sx > sy {
            let grow = 0.5 * (sx * ph - (y1 - y0));
            y0 -= grow;
            y1 += grow;
        } else {
            let grow = 0.5 * (sy * pw - (x1 - x0));
            x0 -= grow;
            x1 += grow;
        }
    }
    ((x0, x1), (y0, y1))
}

/// A tick value with as many decimals as ticks about a tenth of `span`
/// apart need, trailing zeros and the sign of a rounded zero dropped.
fn tick_label(value: f64, span: f64) -> String {
    let step = (span / 10.0).abs();
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor() + 1.0).clamp(0.0, 12.0) as usize
    } else {
        3
    };
    let mut text = format!("{value:.decimals$}");
    if text.contains('.') {
        text = text.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if text == "-0" {
        text = "0".to_string();
    }
    text
}

/// Draws `panels` on `root` of `width` x `height` px, stacked top to
/// bottom in equal parts (one panel fills the image).
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Figure],
    width: u32,
    height: u32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    if let [fig] = panels {
        draw_panel(&root, fig, width, height)?;
    } else {
        let rows = panels.len().max(1);
        let panel_height = height / rows as u32;
        for (area, fig) in root.split_evenly((rows, 1)).iter().zip(panels) {
            draw_panel(area, fig, width, panel_height)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// Draws one figure on `area` of `width` x `height` px.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    width: u32,
    height: u32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let ((x0, x1), (y0, y1)) = bounds(fig, width, height);
    let mut chart = ChartBuilder::on(area)
        .caption(&fig.title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let (x_span, y_span) = (x1 - x0, y1 - y0);
    let x_fmt = move |v: &f64| tick_label(*v, x_span);
    let y_fmt = move |v: &f64| tick_label(*v, y_span);
    chart
        .configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(e)?;
    let mut labelled = false;
    for s in &fig.series {
        let color = match s.color {
            Some(i) => PALETTE[i % PALETTE.len()],
            None => BLACK,
        };
        let style = color.stroke_width(2);
        let drawn = chart
            .draw_series(LineSeries::new(s.points.iter().copied(), style))
            .map_err(e)?;
        if let Some(label) = &s.label {
            labelled = true;
            drawn.label(label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

/// Registers a TrueType font as "sans-serif" for the text of plots.
fn register_font() -> Result<(), PlotError> {
    use std::sync::OnceLock;
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    let result = FONT.get_or_init(|| {
        let env = std::env::var("BOOMSIM_FONT").ok();
        let candidates: Vec<String> = env
            .iter()
            .cloned()
            .chain(FONT_PATHS.iter().map(|s| s.to_string()))
            .collect();
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return Ok(());
                }
            }
        }
        Err(candidates.join(", "))
    });
    result.clone().map_err(|tried| PlotError::NoFont { tried })
}

/// Makes the plot; returns the number of curves drawn (over all panels).
pub fn run(args: &PlotArgs) -> Result<usize, PlotError> {
    let format = format_of(&args.out)?;
    // Never write over an input (creating the output truncates it).
    if let Ok(out) = std::fs::canonicalize(&args.out) {
        if args
            .files
            .iter()
            .any(|f| std::fs::canonicalize(f).is_ok_and(|f| f == out))
        {
            return Err(PlotError::OutIsInput {
                path: args.out.clone(),
            });
        }
    }
    // Fail on an unwritable output before reading any input.
    std::fs::File::create(&args.out).map_err(|source| PlotError::OutWrite {
        path: args.out.clone(),
        source,
    })?;
    register_font()?;
    let panels = match args.kind {
        PlotKind::Orbit => orbit_figures(&args.files)?,
        PlotKind::Snapshots => vec![snapshots_figure(&args.files, args.interval)?],
        PlotKind::Tip => vec![tip_figure(&args.files)?],
        PlotKind::Hub => vec![hub_figure(&args.files)?],
    };
    let size = (args.width.max(200), args.height.max(150));
    let drawn = match format {
        Format::Svg => draw(
            SVGBackend::new(&args.out, size).into_drawing_area(),
            &panels,
            size.0,
            size.1,
        ),
        Format::Png => draw(
            BitMapBackend::new(&args.out, size).into_drawing_area(),
            &panels,
            size.0,
            size.1,
        ),
    };
    drawn.map_err(|reason| PlotError::Draw {
        path: args.out.clone(),
        reason,
    })?;
    Ok(panels.iter().map(|p| p.series.len()).sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cmd {
        #[command(flatten)]
        plot: PlotArgs,
    }

    #[test]
    fn plot_parses_several_files_kind_and_out() {
        let c = Cmd::try_parse_from(["x", "a.mcap", "b.mcap", "--out", "f.png", "--kind", "tip"])
            .unwrap();
        assert_eq!(
            c.plot,
            PlotArgs {
                files: vec!["a.mcap".into(), "b.mcap".into()],
                out: "f.png".into(),
                kind: PlotKind::Tip,
                interval: None,
                width: 1000,
                height: 750,
            }
        );
        assert!(
            Cmd::try_parse_from(["x", "--out", "f.svg"]).is_err(),
            "a file is required"
        );
        assert!(
            Cmd::try_parse_from(["x", "a.mcap"]).is_err(),
            "--out is required"
        );
    }

    /// Hardening (issue 12): `--width 100000 --height 100000` crashed the
    /// bitmap backend after 4.2 GB; the canvas is bounded at parse time,
    /// with the flag and the range named.
    #[test]
    fn plot_canvas_is_bounded() {
        for flag in ["--width", "--height"] {
            let e = Cmd::try_parse_from(["x", "a.mcap", "--out", "f.png", flag, "100000"])
                .unwrap_err()
                .to_string();
            assert!(e.contains(flag) && e.contains("16384"), "{e}");
        }
        let c = Cmd::try_parse_from(["x", "a.mcap", "--out", "f.png", "--width", "16384"]).unwrap();
        assert_eq!(c.plot.width, MAX_PLOT_SIDE);
    }

    /// Hardening: `--kind snapshots --interval 1e-12` ran effectively
    /// forever; beyond MAX_SNAPSHOTS shapes it is refused, saying what
    /// interval would do.
    #[test]
    fn snapshots_at_a_tiny_interval_are_refused() {
        let e = snapshots_figure(&[fixture()], Some(1e-12)).unwrap_err();
        assert!(matches!(e, PlotError::TooManySnapshots { .. }), "{e}");
        let text = e.to_string();
        assert!(
            text.contains("--interval") && text.contains("MAX_SNAPSHOTS"),
            "{text}"
        );
        // The interval it suggests is accepted.
        let PlotError::TooManySnapshots { min, .. } = e else {
            unreachable!()
        };
        assert!(snapshots_figure(&[fixture()], Some(min)).is_ok());
    }

    /// Hardening: the stored configuration of a million elements is
    /// solved for the reference shape at MAX_STATIC_ELEMENTS.
    #[test]
    fn static_reference_of_a_huge_mesh_is_bounded() {
        let mut params = boomsim::config::load(None, &[]).unwrap().params;
        params.solver.elements = 1_000_000;
        assert_eq!(
            Reference::of(&params, &Model::Planar).elements(),
            MAX_STATIC_ELEMENTS
        );
        params.solver.elements = 24;
        assert_eq!(Reference::of(&params, &Model::Planar).elements(), 24);
    }

    /// Hardening: `--out` naming an input recording used to truncate it
    /// before reading; it is refused and the input left whole.
    #[test]
    fn plot_out_over_an_input_is_refused() {
        let dir =
            std::env::temp_dir().join(format!("boomsim-plot-out-is-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let input = dir.join("run.svg");
        std::fs::copy(fixture(), &input).unwrap();
        let before = std::fs::metadata(&input).unwrap().len();
        let args = PlotArgs {
            files: vec![input.clone()],
            out: input.clone(),
            kind: PlotKind::Orbit,
            interval: None,
            width: 1000,
            height: 750,
        };
        assert!(matches!(run(&args), Err(PlotError::OutIsInput { .. })));
        assert_eq!(std::fs::metadata(&input).unwrap().len(), before);
    }

    /// The hub figure reads the hub rate of every state (zero for the
    /// fixed-base fixture).
    #[test]
    fn hub_figure_plots_the_rate_against_time() {
        let fig = hub_figure(&[fixture()]).unwrap();
        assert_eq!(fig.series.len(), 1);
        assert!(fig.series[0].points.len() > 10);
        assert!(fig.series[0].points.iter().all(|&(_, rate)| rate == 0.0));
        assert_eq!(fig.y_label, "hub rate [rad/s]");
    }

    /// Issue 12: a plot of a long recording kept every sample. A decimated
    /// series keeps every sample up to MAX_BUCKETS_PER_SERIES, and beyond
    /// it at most 6 points per bucket, among them, checked against a
    /// brute-force pass over the same samples (the oracle: each run of
    /// `per` consecutive samples, `per` the smallest power of two giving at
    /// most MAX_BUCKETS_PER_SERIES runs), each run's smallest and largest y
    /// and its first and last sample; a one-sample spike survives.
    #[test]
    fn decimated_series_keep_every_spike_in_bounded_points() {
        let short: Vec<(f64, f64)> = (0..MAX_BUCKETS_PER_SERIES)
            .map(|i| (i as f64, (i as f64 * 0.01).sin()))
            .collect();
        let mut d = Decimated::default();
        short.iter().for_each(|&p| d.push(p));
        assert_eq!(d.points(), short, "a short series is kept as it is");

        for n in [MAX_BUCKETS_PER_SERIES + 1, 100_003, 1_000_000] {
            let spike = n * 2 / 3 + 1;
            let sample = |i: usize| {
                let y = if i == spike {
                    50.0
                } else {
                    (i as f64 * 1e-3).sin() + 1e-3 * ((i * 7919) % 13) as f64
                };
                (i as f64, y)
            };
            let mut d = Decimated::default();
            (0..n).for_each(|i| d.push(sample(i)));
            let points = d.points();
            assert!(
                points.len() <= 6 * MAX_BUCKETS_PER_SERIES,
                "{n}: {}",
                points.len()
            );
            // In sample order, every point a sample.
            assert!(points.windows(2).all(|w| w[0].0 < w[1].0));
            assert!(points.iter().all(|&(x, y)| sample(x as usize) == (x, y)));
            assert!(points.contains(&sample(spike)), "{n}: the spike survives");
            let mut per = 1;
            while n.div_ceil(per) > MAX_BUCKETS_PER_SERIES {
                per *= 2;
            }
            for start in (0..n).step_by(per) {
                let run: Vec<(f64, f64)> = (start..(start + per).min(n)).map(sample).collect();
                let lowest = run
                    .iter()
                    .copied()
                    .reduce(|a, b| if b.1 < a.1 { b } else { a });
                let highest = run
                    .iter()
                    .copied()
                    .reduce(|a, b| if b.1 > a.1 { b } else { a });
                for p in [lowest, highest, run.first().copied(), run.last().copied()] {
                    assert!(points.contains(&p.unwrap()), "{n}: run at {start}");
                }
            }
        }
    }

    #[test]
    fn output_format_comes_from_the_extension() {
        assert_eq!(format_of(Path::new("a.SVG")).unwrap(), Format::Svg);
        assert_eq!(format_of(Path::new("a.png")).unwrap(), Format::Png);
        let e = format_of(Path::new("a.pdf")).unwrap_err().to_string();
        assert!(e.contains("a.pdf") && e.contains(".svg or .png"), "{e}");
    }

    fn fixture() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/paper-ex1-nu100.mcap")
    }

    /// The fixture holds every 1 ms of 0.2 s: shapes at 0, 0.05, ... 0.2 s.
    #[test]
    fn snapshots_are_taken_at_each_multiple_of_the_interval() {
        let fig = snapshots_figure(&[fixture()], Some(0.05)).unwrap();
        assert_eq!(fig.series.len(), 5);
        assert!(
            fig.series.iter().all(|s| s.points.len() == 7),
            "6 elements, 7 nodes"
        );
        // Only the first shape of a run is labelled (one legend entry per run).
        assert_eq!(fig.series.iter().filter(|s| s.label.is_some()).count(), 1);
        assert_eq!(
            (fig.x_label.as_str(), fig.y_label.as_str()),
            ("x [m]", "y [m]")
        );
        assert!(matches!(
            snapshots_figure(&[fixture()], Some(0.0)),
            Err(PlotError::Interval { .. })
        ));
    }

    #[test]
    fn orbit_is_normalized_by_the_full_length_with_the_static_shape() {
        let panels = orbit_figures(&[fixture()]).unwrap();
        assert_eq!(panels.len(), 1, "a planar run has one view");
        let fig = &panels[0];
        assert_eq!(fig.series.len(), 2);
        let (run, stat) = (&fig.series[0], &fig.series[1]);
        assert_eq!(stat.color, None, "the static shape is the black reference");
        // The static cantilever starts at the root and has length 1 in units of L.
        assert_eq!(stat.points[0], (0.0, 0.0));
        let chord: f64 = stat
            .points
            .windows(2)
            .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
            .sum();
        assert!(chord <= 1.0 + 1e-3 && chord > 0.9, "{chord}");
        // The first tip position is L0 / L along x.
        assert!((run.points[0].0 - 0.0127 / 0.2794).abs() < 1e-12);
    }

    #[test]
    fn tick_labels_are_short_and_have_no_negative_zero() {
        assert_eq!(tick_label(-1e-17, 0.35), "0");
        assert_eq!(tick_label(0.15000000000000002, 0.35), "0.15");
        assert_eq!(tick_label(-0.25, 0.3), "-0.25");
        assert_eq!(tick_label(1.2, 1.7), "1.2");
        assert_eq!(tick_label(200.0, 1000.0), "200");
    }

    #[test]
    fn equal_aspect_bounds_give_equal_units_per_pixel() {
        let fig = Figure {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: vec![Series {
                label: None,
                color: None,
                points: vec![(0.0, 0.0), (10.0, 1.0)],
            }],
            equal_aspect: true,
        };
        let ((x0, x1), (y0, y1)) = bounds(&fig, 1120, 610);
        // Plot area 1000 x 500 px.
        assert!(((x1 - x0) / 1000.0 - (y1 - y0) / 500.0).abs() < 1e-12);
        assert!(x0 < 0.0 && x1 > 10.0 && y0 < 0.0 && y1 > 1.0);
    }
}
