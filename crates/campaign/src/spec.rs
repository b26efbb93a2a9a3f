//! The sweep spec: parsing (with line numbers), the runs it stands for, shards, and
//! the validation of every grid point before anything runs.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rayon::prelude::*;
use toml_edit::{Item, Key, Table, Value};

use super::SweepError;
use wallfollow_experiment::scenario::{self, Override, Scenario, ScenarioError};

/// Keys allowed at the top of a spec.
const TOP_KEYS: [&str; 6] = ["base", "description", "seeds", "replicates", "set", "grid"];
/// At most this many runs in one sweep.
pub const MAX_RUNS: usize = 10_000_000;
/// At most this many replicates.
const MAX_REPLICATES: i64 = 1_000_000;

/// One value of a grid parameter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Level {
    /// The value as TOML text, passed as an override's VALUE (`"none"`, `0.05`, `true`).
    pub toml: String,
    /// The value as shown in results.csv and plots: a string's content, else `toml`.
    pub label: String,
    /// 1-based line of the value in the spec.
    pub line: usize,
}

/// A grid parameter: a dotted path and its values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Param {
    /// The dotted path, as `run --set` takes it; also the column name.
    pub path: String,
    /// Its values, in the order of the spec.
    pub levels: Vec<Level>,
    /// 1-based line of the key in the spec.
    pub line: usize,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunPlan {
    /// Index of the run, `point × seeds + seed index`.
    pub index: usize,
    /// Its id: the index zero-padded to [`Spec::id_width`] digits.
    pub id: String,
    /// Index of the grid point.
    pub point: usize,
    /// For each parameter, the index of its value at this point.
    pub levels: Vec<usize>,
    /// The run's seed.
    pub seed: u64,
}

/// A parsed sweep spec (see [the module docs](super)).
#[derive(Debug, Clone)]
pub struct Spec {
    /// The spec file, as given.
    pub path: PathBuf,
    /// The base scenario file, resolved against the spec's directory.
    pub base_path: PathBuf,
    /// The base scenario's text, read once.
    pub base_text: String,
    /// The spec's `description`, if any.
    pub description: Option<String>,
    /// Overrides applied to every run (`[set]`), in order, with their lines.
    pub set: Vec<(Override, usize)>,
    /// Grid parameters, in the order of the spec.
    pub params: Vec<Param>,
    /// Seeds, in the order of the spec; every grid point runs each.
    pub seeds: Vec<u64>,
    /// Robot names of the base scenario, in its order (the order of metric columns).
    pub robots: Vec<String>,
    base_line: Option<usize>,
}

/// The seeds of `replicates = n`: 1, 2, ..., n (each noise stream of the simulator
/// is derived from the seed through its own generator, so consecutive seeds are as
/// independent as any; and run `k` is reproduced by `wallfollow run --seed k`).
pub fn replicate_seeds(n: usize) -> Vec<u64> {
    (1..=n as u64).collect()
}

/// 1-based line of byte `offset` of `text`.
fn line_at(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
}

/// Parsing context: the spec's name and text, for messages with lines.
struct Ctx<'a> {
    origin: String,
    text: &'a str,
}

impl Ctx<'_> {
    fn line(&self, span: Option<Range<usize>>) -> Option<usize> {
        span.map(|s| line_at(self.text, s.start))
    }

    fn err(&self, key: &str, span: Option<Range<usize>>, message: impl Into<String>) -> SweepError {
        SweepError::Spec {
            origin: self.origin.clone(),
            line: self.line(span),
            key: key.to_owned(),
            message: message.into(),
        }
    }
}

/// A value as canonical TOML text: strings re-quoted, numbers in their shortest form
/// (`0.30` is `0.3`, `5e-2` is `0.05`), arrays and inline tables rebuilt without
/// comments or line breaks.
fn toml_text(v: &Value) -> String {
    match v {
        Value::String(s) => Value::from(s.value().as_str()).to_string().trim().to_owned(),
        Value::Integer(f) => f.display_repr().trim().to_owned(),
        Value::Float(f) => f.display_repr().trim().to_owned(),
        Value::Boolean(f) => f.display_repr().trim().to_owned(),
        Value::Datetime(f) => f.display_repr().trim().to_owned(),
        Value::Array(a) => format!("[{}]", a.iter().map(toml_text).collect::<Vec<_>>().join(", ")),
        Value::InlineTable(t) => {
            let parts: Vec<String> =
                t.iter().map(|(k, v)| format!("{} = {}", Key::new(k).display_repr(), toml_text(v))).collect();
            if parts.is_empty() { "{}".to_owned() } else { format!("{{ {} }}", parts.join(", ")) }
        }
    }
}

/// The label of a value in results.csv: a string's content, else its TOML text.
fn label(v: &Value) -> String {
    match v {
        Value::String(s) => s.value().clone(),
        other => toml_text(other),
    }
}

/// The segments a key of `[set]` or `[grid]` stands for: a quoted key holding a
/// dotted path (`"robots.leader.pose"`) is that path.
fn segments(key: &str) -> Vec<String> {
    match Key::parse(key) {
        Ok(keys) if !keys.is_empty() => keys.iter().map(|k| k.get().to_owned()).collect(),
        _ => vec![key.to_owned()],
    }
}

/// The dotted path of `segments`, quoting those that are not bare keys.
fn path_text(segments: &[String]) -> String {
    segments.iter().map(|s| Key::new(s.as_str()).display_repr().into_owned()).collect::<Vec<_>>().join(".")
}

/// A leaf of `[set]` or `[grid]`: path, segments, key span, item.
struct Leaf<'a> {
    path: String,
    segments: Vec<String>,
    key_span: Option<Range<usize>>,
    item: &'a Item,
}

/// The leaves under `table` (tables are descended, any other item is a leaf).
fn leaves<'a>(
    ctx: &Ctx<'_>,
    section: &str,
    table: &'a Table,
    prefix: &[String],
    out: &mut Vec<Leaf<'a>>,
) -> Result<(), SweepError> {
    for (k, item) in table.iter() {
        let key_span = table.get_key_value(k).and_then(|(key, _)| key.span());
        let mut segs = prefix.to_vec();
        segs.extend(segments(k));
        match item {
            Item::Table(t) => leaves(ctx, section, t, &segs, out)?,
            Item::ArrayOfTables(_) => {
                return Err(ctx.err(
                    &format!("{section}.{}", path_text(&segs)),
                    key_span,
                    "an array of tables is not a parameter: write the dotted path of a field as the key",
                ));
            }
            _ => out.push(Leaf { path: path_text(&segs), segments: segs, key_span, item }),
        }
    }
    Ok(())
}

/// Checks that a parameter path is allowed.
fn check_path(ctx: &Ctx<'_>, section: &str, leaf: &Leaf<'_>, seen: &[Vec<String>]) -> Result<(), SweepError> {
    let key = format!("{section}.{}", leaf.path);
    if leaf.segments.iter().any(String::is_empty) {
        return Err(ctx.err(&key, leaf.key_span.clone(), "empty key in the dotted path"));
    }
    if leaf.segments == ["experiment", "seed"] {
        return Err(ctx.err(
            &key,
            leaf.key_span.clone(),
            "seeds are given by `seeds = [...]` or `replicates = N` at the top of the spec",
        ));
    }
    if seen.contains(&leaf.segments) {
        return Err(ctx.err(&key, leaf.key_span.clone(), "this path is given twice (in [set] or [grid])"));
    }
    Ok(())
}

impl Spec {
    /// Reads and parses the spec file at `path`, and reads its base scenario.
    ///
    /// # Errors
    /// [`SweepError::SpecIo`] if the file cannot be read, else as [`Spec::parse`].
    pub fn load(path: &Path) -> Result<Spec, SweepError> {
        let text = std::fs::read_to_string(path)
            .map_err(|error| SweepError::SpecIo { path: path.to_owned(), error })?;
        Spec::parse(&text, path)
    }

    /// Parses spec `text` (of the file `path`: the base is resolved against its
    /// directory) and reads the base scenario. Checks the spec itself; grid points
    /// are checked by [`Spec::validate`].
    ///
    /// # Errors
    /// [`SweepError::Spec`] naming the file, the line and the key: syntax, an unknown
    /// key, a missing or unreadable base, a value of the wrong type, an empty list.
    pub fn parse(text: &str, path: &Path) -> Result<Spec, SweepError> {
        let ctx = Ctx { origin: path.display().to_string(), text };
        let doc = toml_edit::Document::parse(text).map_err(|e| {
            ctx.err("syntax", e.span(), format!("TOML syntax error: {}", one_line(e.message())))
        })?;
        let root = doc.as_table();
        for (k, _) in root.iter() {
            if !TOP_KEYS.contains(&k) {
                let span = root.get_key_value(k).and_then(|(key, _)| key.span());
                return Err(ctx.err(
                    k,
                    span,
                    format!("unknown key (a sweep spec has: {})", TOP_KEYS.join(", ")),
                ));
            }
        }
        let key_span = |k: &str| root.get_key_value(k).and_then(|(key, _)| key.span());

        // base
        let base = match root.get("base") {
            None => return Err(ctx.err("base", None, "required, but missing: the scenario file to sweep")),
            Some(item) => match item.as_str() {
                Some(s) if !s.trim().is_empty() => s.to_owned(),
                _ => {
                    return Err(ctx.err(
                        "base",
                        key_span("base"),
                        "must be a non-empty string (a file path)",
                    ));
                }
            },
        };
        let base_path = {
            let p = Path::new(&base);
            if p.is_absolute() { p.to_path_buf() } else { path.parent().unwrap_or(Path::new("")).join(p) }
        };
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| {
            ctx.err(
                "base",
                key_span("base"),
                format!("cannot read the base scenario {}: {e}", base_path.display()),
            )
        })?;

        let description = match root.get("description") {
            None => None,
            Some(item) => Some(
                item.as_str()
                    .ok_or_else(|| ctx.err("description", key_span("description"), "must be a string"))?
                    .to_owned(),
            ),
        };

        // seeds
        let seeds = match (root.get("seeds"), root.get("replicates")) {
            (Some(_), Some(_)) => {
                return Err(ctx.err(
                    "replicates",
                    key_span("replicates"),
                    "give either `seeds = [...]` or `replicates = N`, not both",
                ));
            }
            (Some(item), None) => parse_seeds(&ctx, item, key_span("seeds"))?,
            (None, Some(item)) => {
                let n = item.as_integer().filter(|n| (1..=MAX_REPLICATES).contains(n)).ok_or_else(|| {
                    ctx.err(
                        "replicates",
                        key_span("replicates"),
                        format!("must be an integer from 1 to {MAX_REPLICATES}"),
                    )
                })?;
                replicate_seeds(n as usize)
            }
            (None, None) => vec![base_seed(&base_text).ok_or_else(|| {
                ctx.err(
                    "seeds",
                    None,
                    format!(
                        "no seeds: give `seeds = [...]` or `replicates = N` ({} has no valid experiment.seed)",
                        base_path.display()
                    ),
                )
            })?],
        };

        // [set] and [grid]
        let mut seen: Vec<Vec<String>> = Vec::new();
        let mut set = Vec::new();
        if let Some(item) = root.get("set") {
            let table = item.as_table().ok_or_else(|| {
                ctx.err("set", key_span("set"), "must be a table: [set] then \"dotted.path\" = value lines")
            })?;
            let mut found = Vec::new();
            leaves(&ctx, "set", table, &[], &mut found)?;
            for leaf in found {
                check_path(&ctx, "set", &leaf, &seen)?;
                let value = leaf.item.as_value().ok_or_else(|| {
                    ctx.err(&format!("set.{}", leaf.path), leaf.key_span.clone(), "must be a value")
                })?;
                let line = ctx.line(leaf.key_span.clone()).unwrap_or(0);
                set.push((Override { path: leaf.path.clone(), value: toml_text(value) }, line));
                seen.push(leaf.segments);
            }
        }
        let mut params = Vec::new();
        if let Some(item) = root.get("grid") {
            let table = item.as_table().ok_or_else(|| {
                ctx.err(
                    "grid",
                    key_span("grid"),
                    "must be a table: [grid] then \"dotted.path\" = [values] lines",
                )
            })?;
            let mut found = Vec::new();
            leaves(&ctx, "grid", table, &[], &mut found)?;
            for leaf in found {
                check_path(&ctx, "grid", &leaf, &seen)?;
                let key = format!("grid.{}", leaf.path);
                let array = leaf.item.as_array().ok_or_else(|| {
                    ctx.err(
                        &key,
                        leaf.key_span.clone(),
                        format!(
                            "must be a list of values, e.g. [0.05, 0.06], got {} (a single value goes in [set] or in a list of one)",
                            leaf.item.type_name()
                        ),
                    )
                })?;
                if array.is_empty() {
                    return Err(ctx.err(&key, leaf.key_span.clone(), "empty list: give at least one value"));
                }
                let mut levels: Vec<Level> = Vec::with_capacity(array.len());
                for v in array.iter() {
                    let level = Level {
                        toml: toml_text(v),
                        label: label(v),
                        line: ctx.line(v.span()).or(ctx.line(leaf.key_span.clone())).unwrap_or(0),
                    };
                    if levels.iter().any(|l| l.toml == level.toml) {
                        return Err(ctx.err(&key, v.span(), format!("value {} is listed twice", level.toml)));
                    }
                    levels.push(level);
                }
                let line = ctx.line(leaf.key_span.clone()).unwrap_or(0);
                params.push(Param { path: leaf.path.clone(), levels, line });
                seen.push(leaf.segments);
            }
        }

        let spec = Spec {
            path: path.to_path_buf(),
            base_path,
            robots: robot_names(&base_text),
            base_text,
            description,
            set,
            params,
            seeds,
            base_line: ctx.line(key_span("base")),
        };
        if spec.points().checked_mul(spec.seeds.len()).is_none_or(|n| n > MAX_RUNS) {
            return Err(ctx.err("grid", key_span("grid"), format!("more than {MAX_RUNS} runs")));
        }
        Ok(spec)
    }

    /// Number of grid points (1 without a grid).
    pub fn points(&self) -> usize {
        self.params.iter().fold(1usize, |n, p| n.saturating_mul(p.levels.len()))
    }

    /// Number of runs: grid points × seeds.
    pub fn runs(&self) -> usize {
        self.points() * self.seeds.len()
    }

    /// Digits of a run id: enough for the last index, at least 4.
    pub fn id_width(&self) -> usize {
        self.runs().saturating_sub(1).to_string().len().max(4)
    }

    /// The id of run `index`.
    pub fn run_id(&self, index: usize) -> String {
        format!("{index:0width$}", width = self.id_width())
    }

    /// For each parameter, the index of its value at grid point `point` (the first
    /// parameter varies slowest).
    pub fn levels(&self, point: usize) -> Vec<usize> {
        let mut rest = point;
        let mut out = vec![0; self.params.len()];
        for (slot, p) in out.iter_mut().zip(&self.params).rev() {
            *slot = rest % p.levels.len();
            rest /= p.levels.len();
        }
        out
    }

    /// Run `index` (< [`Spec::runs`]).
    pub fn plan(&self, index: usize) -> RunPlan {
        let n = self.seeds.len();
        let point = index / n;
        RunPlan {
            index,
            id: self.run_id(index),
            point,
            levels: self.levels(point),
            seed: self.seeds[index % n],
        }
    }

    /// The labels of grid point `point`'s values, one per parameter.
    pub fn labels(&self, point: usize) -> Vec<String> {
        self.levels(point).iter().zip(&self.params).map(|(&l, p)| p.levels[l].label.clone()).collect()
    }

    /// The overrides of grid point `point`: `[set]`, then the grid's values.
    pub fn overrides(&self, point: usize) -> Vec<Override> {
        let mut out: Vec<Override> = self.set.iter().map(|(o, _)| o.clone()).collect();
        for (&l, p) in self.levels(point).iter().zip(&self.params) {
            out.push(Override { path: p.path.clone(), value: p.levels[l].toml.clone() });
        }
        out
    }

    /// The base scenario's name in messages.
    pub fn base_origin(&self) -> String {
        self.base_path.display().to_string()
    }

    /// Builds the scenario of grid point `point` with `seed`.
    ///
    /// # Errors
    /// The scenario's error, naming the base file and the `--set` responsible.
    pub fn scenario(&self, point: usize, seed: u64) -> Result<Scenario, ScenarioError> {
        scenario::parse(&self.base_text, &self.base_origin(), &self.overrides(point), Some(seed))
    }

    /// Builds every grid point's scenario once (with the first seed) before anything
    /// runs. A point whose dotted path does not exist or whose value has the wrong
    /// type (or a base that is invalid at every point) is an input error; a point
    /// whose values are merely not allowed (a negative distance, a robot placed in a
    /// wall) is returned as a message: its runs will be recorded as failed.
    ///
    /// # Errors
    /// [`SweepError::Scenario`] for the first such point, naming the spec, the line
    /// and the key responsible.
    pub fn validate(&self) -> Result<Vec<(usize, String)>, SweepError> {
        let seed = self.seeds[0];
        let checked: Vec<Result<(), ScenarioError>> =
            (0..self.points()).into_par_iter().map(|p| self.scenario(p, seed).map(|_| ())).collect();
        let mut invalid = Vec::new();
        for (point, result) in checked.into_iter().enumerate() {
            if let Err(e) = result {
                if is_input_error(&e) {
                    return Err(self.point_error(point, e));
                }
                invalid.push((point, e));
            }
        }
        // no valid point at all (an invalid base or [set]): nothing would run
        if invalid.len() == self.points() {
            let (point, e) = invalid.swap_remove(0);
            return Err(self.point_error(point, e));
        }
        Ok(invalid.into_iter().map(|(p, e)| (p, self.point_error(p, e).to_string())).collect())
    }

    /// The spec key (`set.x` / `grid.x`) and line responsible for a scenario error.
    fn blame(&self, point: usize, e: &ScenarioError) -> Option<(String, usize)> {
        let path = e.override_text().map(|t| t.split_once('=').map_or(t, |(p, _)| p)).or(e.field())?;
        let norm = |p: &str| segments_of_path(p);
        let target = norm(path);
        let matches = |p: &str| {
            let s = norm(p);
            target.starts_with(&s) || s.starts_with(&target)
        };
        let levels = self.levels(point);
        for (p, &l) in self.params.iter().zip(&levels) {
            if matches(&p.path) {
                let level = &p.levels[l];
                return Some((format!("grid.{} = {}", p.path, level.toml), level.line));
            }
        }
        for (o, line) in &self.set {
            if matches(&o.path) {
                return Some((format!("set.{} = {}", o.path, o.value), *line));
            }
        }
        None
    }

    /// The input error for grid point `point`.
    fn point_error(&self, point: usize, error: ScenarioError) -> SweepError {
        let (key, line) = match self.blame(point, &error) {
            Some((key, line)) => (key, Some(line)),
            None if self.params.is_empty() => ("base".to_owned(), self.base_line),
            None => {
                let levels = self.levels(point);
                let parts: Vec<String> = self
                    .params
                    .iter()
                    .zip(&levels)
                    .map(|(p, &l)| format!("{} = {}", p.path, p.levels[l].toml))
                    .collect();
                (format!("grid point {{ {} }}", parts.join(", ")), self.base_line)
            }
        };
        SweepError::Scenario { origin: self.path.display().to_string(), line, key, error: Box::new(error) }
    }

    /// A hash of everything that decides the runs and their results: the base
    /// scenario's text, the overrides, the grid and the seeds (16 hex digits).
    pub fn fingerprint(&self) -> String {
        let mut h = Fnv::new();
        h.str("wallfollow-sweep/1");
        h.str(&self.base_text);
        for (o, _) in &self.set {
            h.str(&o.path);
            h.str(&o.value);
        }
        for p in &self.params {
            h.str(&p.path);
            h.u64(p.levels.len() as u64);
            for l in &p.levels {
                h.str(&l.toml);
            }
        }
        h.u64(self.seeds.len() as u64);
        for &s in &self.seeds {
            h.u64(s);
        }
        format!("{:016x}", h.0)
    }
}

/// The segments of a dotted path (as the overrides read it).
fn segments_of_path(p: &str) -> Vec<String> {
    match Key::parse(p) {
        Ok(keys) => keys.iter().map(|k| k.get().to_owned()).collect(),
        Err(_) => vec![p.to_owned()],
    }
}

/// Whether a scenario error means the spec is wrong (a path that does not exist, a
/// value of the wrong type, an unknown name: anything but a value out of range at
/// one grid point, [`ScenarioError::is_value_error`]).
pub(crate) fn is_input_error(e: &ScenarioError) -> bool {
    !e.is_value_error()
}

fn parse_seeds(ctx: &Ctx<'_>, item: &Item, span: Option<Range<usize>>) -> Result<Vec<u64>, SweepError> {
    let array = item
        .as_array()
        .ok_or_else(|| ctx.err("seeds", span.clone(), "must be a list of integers >= 0, e.g. [1, 2, 3]"))?;
    if array.is_empty() {
        return Err(ctx.err("seeds", span, "empty list: give at least one seed"));
    }
    let mut seeds = Vec::with_capacity(array.len());
    for v in array.iter() {
        let seed = v.as_integer().filter(|&s| s >= 0).ok_or_else(|| {
            ctx.err("seeds", v.span(), format!("must be integers >= 0, got {}", toml_text(v)))
        })? as u64;
        if seeds.contains(&seed) {
            return Err(ctx.err("seeds", v.span(), format!("seed {seed} is listed twice")));
        }
        seeds.push(seed);
    }
    Ok(seeds)
}

/// `experiment.seed` of the base scenario, if it is an integer >= 0.
fn base_seed(text: &str) -> Option<u64> {
    let doc = toml_edit::Document::parse(text).ok()?;
    let seed = doc.as_table().get("experiment")?.get("seed")?.as_integer()?;
    u64::try_from(seed).ok()
}

/// The robot names of a scenario text, in order (best effort: unnamed robots skipped).
fn robot_names(text: &str) -> Vec<String> {
    let Ok(doc) = toml_edit::Document::parse(text) else { return Vec::new() };
    match doc.as_table().get("robots") {
        Some(Item::ArrayOfTables(a)) => {
            a.iter().filter_map(|t| t.get("name").and_then(Item::as_str).map(str::to_owned)).collect()
        }
        Some(Item::Value(Value::Array(a))) => {
            a.iter().filter_map(|v| v.as_inline_table()?.get("name")?.as_str().map(str::to_owned)).collect()
        }
        _ => Vec::new(),
    }
}

fn one_line(s: &str) -> String {
    s.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// 64-bit FNV-1a, with length-prefixed fields.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.bytes(s.as_bytes());
    }
}

/// One of `n` disjoint slices of a sweep: the runs whose index mod `n` is `k`
/// (`--shard K/N`, K from 0 as Slurm's array task ids).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This slice, `0..n`.
    pub k: usize,
    /// Number of slices, >= 1.
    pub n: usize,
}

impl Shard {
    /// The whole sweep, `0/1`.
    pub const ALL: Shard = Shard { k: 0, n: 1 };

    /// Whether run `index` is in this slice.
    pub fn contains(self, index: usize) -> bool {
        index % self.n == self.k
    }

    /// Parses `K/N` for the spec `origin`.
    ///
    /// # Errors
    /// [`SweepError::Shard`] naming the spec and the argument.
    pub fn parse_for(text: &str, origin: &Path) -> Result<Shard, SweepError> {
        text.parse::<Shard>().map_err(|message| SweepError::Shard {
            origin: origin.display().to_string(),
            text: text.to_owned(),
            message,
        })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let usage = "expected K/N with 0 <= K < N, e.g. 0/4 (K as Slurm's $SLURM_ARRAY_TASK_ID)";
        let (k, n) = s.trim().split_once('/').ok_or_else(|| format!("no `/`: {usage}"))?;
        let k: usize = k.trim().parse().map_err(|_| format!("K is not a number >= 0: {usage}"))?;
        let n: usize = n.trim().parse().map_err(|_| format!("N is not a number >= 1: {usage}"))?;
        if n == 0 {
            return Err(format!("N must be at least 1: {usage}"));
        }
        if k >= n {
            return Err(format!("K = {k} is not below N = {n}: {usage}"));
        }
        Ok(Shard { k, n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(dir: &Path, spec: &str) -> PathBuf {
        std::fs::create_dir_all(dir.join("scenarios")).unwrap();
        let fig4 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
        std::fs::copy(fig4, dir.join("scenarios/base.toml")).unwrap();
        std::fs::create_dir_all(dir.join("sweeps")).unwrap();
        let p = dir.join("sweeps/s.toml");
        std::fs::write(&p, spec).unwrap();
        p
    }

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("wallfollow-spec-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    const SPEC: &str = r#"base = "../scenarios/base.toml"
seeds = [1, 2, 3]
[set]
"experiment.duration_s" = 2.0
[grid]
"robots.follower.track.mirror_filter" = ["none", "farther"]
media.rab.reflections = [true, false]
"robots.leader.pose" = [[0.30, 0.075, 0.0]]
"#;

    #[test]
    fn parses_paths_values_and_seeds() {
        let d = tmp("parse");
        let s = Spec::load(&fixture(&d, SPEC)).unwrap();
        assert_eq!(s.seeds, [1, 2, 3]);
        assert_eq!(s.set.len(), 1);
        assert_eq!(s.set[0].0.path, "experiment.duration_s");
        assert_eq!(s.set[0].0.value, "2.0");
        let paths: Vec<&str> = s.params.iter().map(|p| p.path.as_str()).collect();
        assert_eq!(
            paths,
            ["robots.follower.track.mirror_filter", "media.rab.reflections", "robots.leader.pose"]
        );
        assert_eq!(s.params[0].levels[0].toml, "\"none\"");
        assert_eq!(s.params[0].levels[0].label, "none");
        assert_eq!(s.params[1].levels[1].toml, "false");
        // canonical TOML text: 0.30 is 0.3
        assert_eq!(s.params[2].levels[0].toml, "[0.3, 0.075, 0.0]");
        assert_eq!(s.params[1].line, 7);
        assert_eq!(s.robots, ["leader", "follower"]);
        assert_eq!(s.points(), 4);
        assert_eq!(s.runs(), 12);
        // row-major: first parameter slowest, seeds fastest
        let p = s.plan(7);
        assert_eq!((p.point, p.seed, p.id.as_str()), (2, 2, "0007"));
        assert_eq!(p.levels, [1, 0, 0]);
        assert_eq!(s.labels(2), ["farther", "true", "[0.3, 0.075, 0.0]"]);
        let o = s.overrides(3);
        assert_eq!(o.len(), 4);
        assert_eq!(o[2].to_string(), "media.rab.reflections=false");
        assert!(s.validate().unwrap().is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn replicates_give_deterministic_seeds() {
        let a = replicate_seeds(20);
        assert_eq!(a, replicate_seeds(20));
        assert_eq!(&replicate_seeds(50)[..20], &a[..]);
        assert_eq!(&a[..4], [1, 2, 3, 4]);
        assert_eq!(a.len(), 20);
        let d = tmp("repl");
        let s = Spec::load(&fixture(&d, "base = \"../scenarios/base.toml\"\nreplicates = 5\n")).unwrap();
        assert_eq!(s.seeds, replicate_seeds(5));
        assert_eq!(s.points(), 1);
        // no seeds at all: the base's experiment.seed
        let s = Spec::load(&fixture(&d, "base = \"../scenarios/base.toml\"\n")).unwrap();
        assert_eq!(s.seeds, [7]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn shards_are_disjoint_and_complete() {
        for n in 1..7 {
            let mut hits = vec![0; 23];
            for k in 0..n {
                let shard: Shard = format!("{k}/{n}").parse().unwrap();
                for (i, h) in hits.iter_mut().enumerate() {
                    *h += usize::from(shard.contains(i));
                }
            }
            assert!(hits.iter().all(|&h| h == 1), "n = {n}: {hits:?}");
        }
        for bad in ["3/2", "0/0", "x", "1", "-1/2", "1/x", "2/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        assert_eq!(" 1/3 ".parse::<Shard>().unwrap(), Shard { k: 1, n: 3 });
    }

    #[test]
    fn bad_specs_name_key_and_line() {
        let d = tmp("bad");
        let cases: [(&str, &str, usize, &str); 9] = [
            ("base = \"../scenarios/base.toml\"\nseedz = [1]\n", "seedz", 2, "unknown key"),
            ("seeds = [1]\n", "base", 0, "required"),
            ("base = \"../scenarios/nope.toml\"\n", "base", 1, "cannot read"),
            ("base = \"../scenarios/base.toml\"\nseeds = []\n", "seeds", 2, "empty"),
            ("base = \"../scenarios/base.toml\"\nseeds = [1, -2]\n", "seeds", 2, ">= 0"),
            ("base = \"../scenarios/base.toml\"\n[grid]\n\"a.b\" = []\n", "grid.a.b", 3, "empty list"),
            ("base = \"../scenarios/base.toml\"\n[grid]\n\"a.b\" = 3\n", "grid.a.b", 3, "list of values"),
            (
                "base = \"../scenarios/base.toml\"\n[grid]\n\"experiment.seed\" = [1]\n",
                "experiment.seed",
                3,
                "seeds",
            ),
            ("base = \"../scenarios/base.toml\"\nseeds = [1]\nreplicates = 3\n", "replicates", 3, "not both"),
        ];
        for (text, key, line, needle) in cases {
            let e = Spec::load(&fixture(&d, text)).unwrap_err();
            let msg = e.to_string();
            assert!(e.is_input(), "{msg}");
            assert!(msg.starts_with(&d.join("sweeps/s.toml").display().to_string()), "{msg}");
            assert!(msg.contains(key) && msg.contains(needle), "{text:?}: {msg}");
            if line > 0 {
                assert!(msg.contains(&format!("s.toml:{line}:")), "{text:?}: {msg}");
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn grid_points_validated_before_running() {
        let d = tmp("validate");
        let unknown = "base = \"../scenarios/base.toml\"\n[grid]\n\"media.rab.reflection\" = [true]\n";
        let e = Spec::load(&fixture(&d, unknown)).unwrap().validate().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("s.toml:3: grid.media.rab.reflection = true"), "{msg}");
        assert!(msg.contains("unknown field"), "{msg}");
        let robot =
            "base = \"../scenarios/base.toml\"\n[grid]\n\"robots.folower.track.distance_m\" = [0.1]\n";
        let msg = Spec::load(&fixture(&d, robot)).unwrap().validate().unwrap_err().to_string();
        assert!(
            msg.contains("grid.robots.folower.track.distance_m") && msg.contains("unknown robot"),
            "{msg}"
        );
        let ty = "base = \"../scenarios/base.toml\"\n[grid]\n\"media.rab.reflections\" = [\n  true,\n  \"yes\",\n]\n";
        let msg = Spec::load(&fixture(&d, ty)).unwrap().validate().unwrap_err().to_string();
        assert!(msg.contains("s.toml:5: grid.media.rab.reflections = \"yes\""), "{msg}");
        // a value out of range at one point only: that point's runs will fail
        let range =
            "base = \"../scenarios/base.toml\"\n[grid]\n\"robots.follower.track.distance_m\" = [0.1, -0.1]\n";
        let bad = Spec::load(&fixture(&d, range)).unwrap().validate().unwrap();
        assert_eq!(bad.len(), 1);
        assert_eq!(bad[0].0, 1);
        // ... but out of range everywhere is bad input
        let all = "base = \"../scenarios/base.toml\"\n[set]\n\"robots.follower.track.distance_m\" = -0.1\n";
        assert!(Spec::load(&fixture(&d, all)).unwrap().validate().is_err());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn fingerprint_follows_the_runs() {
        let d = tmp("fp");
        let a = Spec::load(&fixture(&d, SPEC)).unwrap().fingerprint();
        assert_eq!(a, Spec::load(&fixture(&d, &format!("# comment\n{SPEC}"))).unwrap().fingerprint());
        let b = Spec::load(&fixture(&d, &SPEC.replace("[1, 2, 3]", "[1, 2, 4]"))).unwrap().fingerprint();
        assert_ne!(a, b);
        let _ = std::fs::remove_dir_all(&d);
    }
}
