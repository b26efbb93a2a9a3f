//! Field paths, and tracing a field back to where its value came from: a line of
//! the scenario file or a `--set` override.
//!
//! Overrides are applied to a `toml_edit` document that is then printed and
//! deserialised, so a span reported by the deserialiser points into that printed
//! text, not into the user's file. Spans are therefore turned into field paths
//! ([`path_at`]), and paths are looked up in the user's file, or attributed to the
//! override that set them ([`Context::location`]).

use std::fmt::Write as _;
use std::ops::Range;

use toml_edit::{Item, Table, TableLike, Value};

use super::error::{Location, Problem, ScenarioError};

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Seg {
    /// A table key.
    Key(String),
    /// An array (or array of tables) index.
    Index(usize),
}

/// A path from the document root to a field.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct FieldPath(pub(crate) Vec<Seg>);

impl FieldPath {
    /// The document root.
    pub(crate) fn root() -> Self {
        FieldPath(Vec::new())
    }

    /// This path followed by a key.
    pub(crate) fn k(&self, key: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(key.to_owned()));
        p
    }

    /// This path followed by an index.
    pub(crate) fn i(&self, index: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(index));
        p
    }

    /// Whether `prefix` is this path or one of its ancestors.
    pub(crate) fn starts_with(&self, prefix: &FieldPath) -> bool {
        self.0.starts_with(&prefix.0)
    }

    /// The robot index if this path is `robots[i]...`.
    fn robot_index(&self) -> Option<usize> {
        match self.0.as_slice() {
            [Seg::Key(k), Seg::Index(i), ..] if k == "robots" => Some(*i),
            _ => None,
        }
    }
}

/// Whether `key` can be written bare in a dotted path.
fn is_bare_key(key: &str) -> bool {
    !key.is_empty() && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn push_key(out: &mut String, key: &str) {
    if !out.is_empty() {
        out.push('.');
    }
    if is_bare_key(key) {
        out.push_str(key);
    } else {
        let _ = write!(out, "{key:?}");
    }
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// A node of a `toml_edit` tree, whatever its container.
#[derive(Clone, Copy)]
enum Node<'a> {
    Item(&'a Item),
    Table(&'a Table),
    Value(&'a Value),
}

impl<'a> Node<'a> {
    fn table_like(self) -> Option<&'a dyn TableLike> {
        match self {
            Node::Item(i) => i.as_table_like(),
            Node::Table(t) => Some(t),
            Node::Value(v) => v.as_inline_table().map(|t| t as &dyn TableLike),
        }
    }

    /// Child at `seg`, with the span that best marks it (its key, else itself).
    fn child(self, seg: &Seg) -> Option<(Node<'a>, Option<Range<usize>>)> {
        match seg {
            Seg::Key(k) => {
                let (key, item) = self.table_like()?.get_key_value(k)?;
                Some((Node::Item(item), key.span().or_else(|| item.span())))
            }
            Seg::Index(i) => match self {
                Node::Item(Item::ArrayOfTables(a)) => {
                    let t = a.get(*i)?;
                    Some((Node::Table(t), t.span()))
                }
                Node::Item(Item::Value(Value::Array(a))) | Node::Value(Value::Array(a)) => {
                    let v = a.get(*i)?;
                    Some((Node::Value(v), v.span()))
                }
                _ => None,
            },
        }
    }
}

/// Whether span `outer` contains span `inner`.
fn contains(outer: Option<Range<usize>>, inner: &Range<usize>) -> bool {
    outer.is_some_and(|o| o.start <= inner.start && inner.end <= o.end)
}

/// The path of the deepest field of `root` whose text contains `span` (a span of the
/// text `root` was parsed from). An empty span at the start means the root table
/// (the deserialiser reports fields missing at the top level so).
pub(crate) fn path_at(root: &Table, span: &Range<usize>) -> FieldPath {
    let mut path = FieldPath::root();
    if span.is_empty() && span.start == 0 {
        return path;
    }
    locate_table(root, span, &mut path);
    path
}

fn locate_table(t: &dyn TableLike, span: &Range<usize>, out: &mut FieldPath) -> bool {
    for (k, item) in t.iter() {
        out.0.push(Seg::Key(k.to_owned()));
        if contains(t.key(k).and_then(|k| k.span()), span) || locate_item(item, span, out) {
            return true;
        }
        out.0.pop();
    }
    false
}

fn locate_item(item: &Item, span: &Range<usize>, out: &mut FieldPath) -> bool {
    match item {
        Item::None => false,
        Item::Value(v) => locate_value(v, span, out),
        Item::Table(t) => locate_table(t, span, out) || contains(t.span(), span),
        Item::ArrayOfTables(a) => {
            for (i, t) in a.iter().enumerate() {
                out.0.push(Seg::Index(i));
                if locate_table(t, span, out) || contains(t.span(), span) {
                    return true;
                }
                out.0.pop();
            }
            false
        }
    }
}

fn locate_value(v: &Value, span: &Range<usize>, out: &mut FieldPath) -> bool {
    match v {
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                out.0.push(Seg::Index(i));
                if locate_value(e, span, out) {
                    return true;
                }
                out.0.pop();
            }
        }
        Value::InlineTable(t) if locate_table(t, span, out) => return true,
        _ => {}
    }
    contains(v.span(), span)
}

/// Names of the robots of a document, in order (empty where a robot has none).
pub(crate) fn robot_names(root: &Table) -> Vec<String> {
    let name = |t: Option<&dyn TableLike>| {
        t.and_then(|t| t.get("name")).and_then(|n| n.as_str()).unwrap_or_default().to_owned()
    };
    match root.get("robots") {
        Some(Item::ArrayOfTables(a)) => a.iter().map(|t| name(Some(t))).collect(),
        Some(Item::Value(Value::Array(a))) => {
            a.iter().map(|v| name(v.as_inline_table().map(|t| t as &dyn TableLike))).collect()
        }
        _ => Vec::new(),
    }
}

/// An applied override: the path it resolved to and its text `PATH=VALUE`.
#[derive(Debug, Clone)]
pub(crate) struct Applied {
    pub(crate) path: FieldPath,
    pub(crate) text: String,
}

/// Everything needed to turn a field path into a one-line error.
pub(crate) struct Context<'a> {
    /// File name, for messages.
    pub(crate) origin: &'a str,
    /// The user's text.
    text: &'a str,
    /// The user's document, with spans into `text`.
    original: &'a Table,
    /// Overrides, in the order applied.
    applied: &'a [Applied],
    /// Robot names after the overrides, in order.
    names: Vec<String>,
}

impl<'a> Context<'a> {
    pub(crate) fn new(
        origin: &'a str,
        text: &'a str,
        original: &'a Table,
        applied: &'a [Applied],
        names: Vec<String>,
    ) -> Self {
        Context { origin, text, original, applied, names }
    }

    /// A robot's name if it names the robot unambiguously.
    pub(crate) fn robot_label(&self, i: usize) -> Option<&str> {
        let n = self.names.get(i)?;
        let unique = self.names.iter().filter(|m| *m == n).count() == 1;
        (unique && !n.is_empty()).then_some(n.as_str())
    }

    /// The path as the user reads it: `robots.follower.track.target`,
    /// `arena.walls[0].points[2]`; a robot without a unique name is `robots[3]`.
    pub(crate) fn field_name(&self, path: &FieldPath) -> String {
        let mut out = String::new();
        let robot = path.robot_index();
        for (n, seg) in path.0.iter().enumerate() {
            match seg {
                Seg::Key(k) => push_key(&mut out, k),
                Seg::Index(i) => match (n, robot.and_then(|r| self.robot_label(r))) {
                    (1, Some(name)) => push_key(&mut out, name),
                    _ => {
                        let _ = write!(out, "[{i}]");
                    }
                },
            }
        }
        if out.is_empty() { "(top level)".to_owned() } else { out }
    }

    /// The node at `path` in the user's file: `None` if absent, else the span that
    /// marks it (if it has one).
    fn in_original(&self, path: &FieldPath) -> Option<Option<Range<usize>>> {
        let mut node = Node::Table(self.original);
        let mut span = None;
        for seg in &path.0 {
            let (child, s) = node.child(seg)?;
            node = child;
            span = s;
        }
        Some(span)
    }

    /// Where the value at `path` came from.
    ///
    /// An override whose path is `path`, an ancestor or a part of it set the value. Else
    /// the value (or, if absent, its nearest ancestor) is in the file, unless that
    /// ancestor was itself created by an override (a table a `--set` made).
    pub(crate) fn location(&self, path: &FieldPath) -> Location {
        if let Some(a) =
            self.applied.iter().rev().find(|a| path.starts_with(&a.path) || a.path.starts_with(path))
        {
            return Location::Override(a.text.clone());
        }
        let mut p = path.clone();
        loop {
            match self.in_original(&p) {
                Some(Some(span)) => {
                    let (line, _) = line_column(self.text, span.start);
                    return Location::Line { line, column: None };
                }
                Some(None) => {}
                None => {
                    if let Some(a) = self.applied.iter().rev().find(|a| a.path.starts_with(&p)) {
                        return Location::Override(a.text.clone());
                    }
                }
            }
            if p.0.pop().is_none() {
                return Location::Unknown;
            }
        }
    }

    /// `line 7` or `--set PATH=VALUE`, to mention a second place in a message.
    pub(crate) fn describe(&self, path: &FieldPath) -> String {
        match self.location(path) {
            Location::Line { line, .. } => format!("line {line}"),
            Location::Override(text) => format!("--set {text}"),
            Location::Unknown => "defaults".to_owned(),
        }
    }

    /// The error for a value at `path` that has the right type but is not allowed
    /// ([`Problem::Value`]).
    pub(crate) fn error(&self, path: &FieldPath, message: impl Into<String>) -> ScenarioError {
        self.invalid(path, message.into(), Problem::Value)
    }

    /// The error for input at `path` that does not fit the format: unknown or
    /// missing, of the wrong type, naming nothing that exists ([`Problem::Shape`]).
    pub(crate) fn shape_error(&self, path: &FieldPath, message: impl Into<String>) -> ScenarioError {
        self.invalid(path, message.into(), Problem::Shape)
    }

    fn invalid(&self, path: &FieldPath, message: String, problem: Problem) -> ScenarioError {
        ScenarioError::Invalid {
            origin: self.origin.to_owned(),
            location: self.location(path),
            field: self.field_name(path),
            message,
            problem,
        }
    }
}
