//! `--set PATH=VALUE` overrides, applied to a `toml_edit` document.

use toml_edit::{DocumentMut, InlineTable, Item, Key, Table, TableLike, Value};

use super::locate::{FieldPath, Seg};

/// Parses an override's value: a TOML value (number, boolean, array, inline table,
/// quoted string), or else the text itself as a string (so `mirror_filter=none`
/// works without quotes).
pub(crate) fn parse_value(value: &str) -> Value {
    let trimmed = value.trim();
    match trimmed.parse::<Value>() {
        Ok(mut v) => {
            v.decor_mut().clear();
            v
        }
        Err(_) => Value::from(trimmed),
    }
}

/// Sets `path` (dotted; `robots.<name>.…` addresses the robot whose `name` is
/// `<name>`; a number addresses an array element) to `value` (parsed as by
/// [`super::Override`]) in `doc`, creating missing tables on the way.
///
/// # Errors
/// A message (without the override itself) for a malformed path, an unknown robot,
/// or a path that goes through something that is not a table.
pub fn apply_override(doc: &mut DocumentMut, path: &str, value: &str) -> Result<(), String> {
    apply(doc, path, value).map(|_| ())
}

/// [`apply_override`], returning the path the override resolved to (robot names
/// replaced by their index).
pub(crate) fn apply(doc: &mut DocumentMut, path: &str, value: &str) -> Result<FieldPath, String> {
    let keys = Key::parse(path).map_err(|e| format!("invalid path: {}", one_line(e.message())))?;
    let keys: Vec<String> = keys.iter().map(|k| k.get().to_owned()).collect();
    if keys.is_empty() {
        return Err("empty path".to_owned());
    }
    let mut resolved = FieldPath::root();
    set_in(doc.as_table_mut(), false, &keys, 0, &mut resolved, parse_value(value))?;
    Ok(resolved)
}

/// Joins a possibly multi-line message into one line.
pub(crate) fn one_line(s: &str) -> String {
    s.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// The user's path up to and including key `n`.
fn shown(keys: &[String], n: usize) -> String {
    keys[..=n.min(keys.len() - 1)].join(".")
}

/// Element `element` (a robot name under `robots`, else an index) of an array.
fn element_index(
    keys: &[String],
    n: usize,
    robots: bool,
    names: impl Iterator<Item = Option<String>>,
    len: usize,
) -> Result<usize, String> {
    let element = &keys[n];
    if robots {
        let names: Vec<Option<String>> = names.collect();
        if let Some(i) = names.iter().position(|m| m.as_deref() == Some(element.as_str())) {
            return Ok(i);
        }
        let list: Vec<&str> = names.iter().flatten().map(String::as_str).collect();
        return Err(if list.is_empty() {
            format!("unknown robot \"{element}\" (the scenario has no named robots)")
        } else {
            format!("unknown robot \"{element}\" (robots are: {})", list.join(", "))
        });
    }
    match element.parse::<usize>() {
        Ok(i) if i < len => Ok(i),
        Ok(i) => Err(format!("`{}` has {len} elements, no index {i}", shown(keys, n.saturating_sub(1)))),
        Err(_) => Err(format!("`{}` is an array: expected an index, got \"{element}\"", shown(keys, n - 1))),
    }
}

fn set_in(
    table: &mut dyn TableLike,
    inline: bool,
    keys: &[String],
    n: usize,
    resolved: &mut FieldPath,
    value: Value,
) -> Result<(), String> {
    let key = keys[n].as_str();
    resolved.0.push(Seg::Key(key.to_owned()));
    if n + 1 == keys.len() {
        match table.get_mut(key) {
            Some(item) => *item = Item::Value(value),
            None => {
                table.insert(key, Item::Value(value));
            }
        }
        return Ok(());
    }
    if table.get(key).is_none() {
        // A table made inside an inline table is inline; inside a dotted-key table
        // it is dotted (a `[header]` cannot extend a table defined by dotted keys).
        let new = if inline {
            Item::Value(Value::InlineTable(InlineTable::new()))
        } else {
            let mut t = Table::new();
            t.set_implicit(true);
            t.set_dotted(table.is_dotted());
            Item::Table(t)
        };
        table.insert(key, new);
    }
    let child = table.get_mut(key).ok_or_else(|| format!("cannot create `{}`", shown(keys, n)))?;
    descend(child, keys, n + 1, resolved, value)
}

/// Continues at `keys[n]` inside `item` (the value at `keys[n - 1]`).
fn descend(
    item: &mut Item,
    keys: &[String],
    n: usize,
    resolved: &mut FieldPath,
    value: Value,
) -> Result<(), String> {
    let robots = resolved.0.len() == 1 && resolved.0[0] == Seg::Key("robots".to_owned());
    match item {
        Item::Table(t) => set_in(t, false, keys, n, resolved, value),
        Item::Value(Value::InlineTable(t)) => set_in(t, true, keys, n, resolved, value),
        Item::ArrayOfTables(a) => {
            let names = a.iter().map(|t| t.get("name").and_then(Item::as_str).map(str::to_owned));
            let i = element_index(keys, n, robots, names, a.len())?;
            resolved.0.push(Seg::Index(i));
            if n + 1 == keys.len() {
                return Err(element_needs_field(keys, n, robots));
            }
            let t = a.get_mut(i).ok_or_else(|| format!("no element {i}"))?;
            set_in(t, false, keys, n + 1, resolved, value)
        }
        Item::Value(Value::Array(a)) => {
            let names = a
                .iter()
                .map(|v| v.as_inline_table().and_then(|t| t.get("name")).and_then(Value::as_str))
                .map(|s| s.map(str::to_owned));
            let i = element_index(keys, n, robots, names, a.len())?;
            resolved.0.push(Seg::Index(i));
            let e = a.get_mut(i).ok_or_else(|| format!("no element {i}"))?;
            if n + 1 == keys.len() {
                if robots {
                    return Err(element_needs_field(keys, n, robots));
                }
                *e = value;
                return Ok(());
            }
            match e {
                Value::InlineTable(t) => set_in(t, true, keys, n + 1, resolved, value),
                other => Err(not_a_table(keys, n, other.type_name())),
            }
        }
        other => Err(not_a_table(keys, n - 1, other.type_name())),
    }
}

fn element_needs_field(keys: &[String], n: usize, robots: bool) -> String {
    if robots {
        format!("`{}` names a robot: add one of its fields, e.g. `{}.pose`", shown(keys, n), shown(keys, n))
    } else {
        format!("`{}` is a table: add one of its fields", shown(keys, n))
    }
}

fn not_a_table(keys: &[String], n: usize, type_name: &str) -> String {
    let article = if type_name.starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" };
    format!("`{}` is {article} {type_name}, not a table", shown(keys, n))
}
