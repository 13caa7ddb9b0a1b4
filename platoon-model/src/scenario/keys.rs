//! Key paths: the dotted form of `--set` (`disturbances.0.profile`) and the bracket form of
//! errors (`disturbances[0].profile`), and where a scenario file sets a key (its own table, its
//! line).

/// Whether the path `prefix` is `key` or one of its ancestors (both dotted, or both in the
/// bracket form of [`bracket_path`]).
pub(super) fn path_covers(prefix: &str, key: &str) -> bool {
    key == prefix
        || key
            .strip_prefix(prefix)
            .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}

/// One step of a bracket-form key path (`disturbances[0].profile`).
enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

fn segments(key: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for piece in key.split('.').filter(|p| !p.is_empty()) {
        let mut rest = piece;
        if let Some(open) = rest.find('[') {
            if open > 0 {
                out.push(Segment::Key(&rest[..open]));
            }
            rest = &rest[open..];
            while let Some(close) = rest.find(']') {
                if let Ok(i) = rest[1..close].parse() {
                    out.push(Segment::Index(i));
                }
                rest = &rest[close + 1..];
            }
        } else {
            out.push(Segment::Key(rest));
        }
    }
    out
}

/// Whether the file's own table sets `key` (bracket form): the key itself, or an array or value
/// above it (arrays and values replace whole).
pub(super) fn table_has(user: &toml::Table, key: &str) -> bool {
    let segs = segments(key);
    let Some(Segment::Key(first)) = segs.first() else {
        return false;
    };
    let Some(mut v) = user.get(*first) else {
        return false;
    };
    for seg in &segs[1..] {
        v = match (v, seg) {
            (toml::Value::Table(t), Segment::Key(k)) => match t.get(*k) {
                Some(v) => v,
                None => return false,
            },
            _ => return true,
        };
    }
    true
}

/// `FILE:LINE` of `key` (bracket form) in the scenario file `text`: the line of the deepest part
/// of the key that the file spells out; `FILE` alone if it spells out none.
pub(super) fn file_origin(label: &str, text: &str, key: &str) -> String {
    match line_of(text, key) {
        Some(line) => format!("{label}:{line}"),
        None => label.to_string(),
    }
}

fn line_of(text: &str, key: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(text).ok()?;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    let mut value: Option<&DeValue> = None;
    let mut at: Option<usize> = None;
    for seg in segments(key) {
        let (span, next) = match (seg, table, value) {
            (Segment::Key(k), Some(t), _) => {
                let Some((name, v)) = t.iter().find(|(name, _)| name.get_ref() == k) else {
                    break;
                };
                (name.span().start, v.get_ref())
            }
            (Segment::Index(i), _, Some(DeValue::Array(a))) => {
                let Some(v) = a.get(i) else { break };
                (v.span().start, v.get_ref())
            }
            _ => break,
        };
        at = Some(span);
        table = match next {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
        value = Some(next);
    }
    at.map(|offset| text[..offset.min(text.len())].matches('\n').count() + 1)
}

/// `disturbances.0.profile` -> `disturbances[0].profile`, the form error paths use.
pub(super) fn bracket_path(key: &str) -> String {
    let mut out = String::new();
    for part in key.split('.') {
        if part.parse::<usize>().is_ok() {
            out.push_str(&format!("[{part}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(part);
        }
    }
    out
}
