//! Finding fields in TOML source: the line and column of a field given its path, and the
//! path of the field at a byte offset. Used to make every input error name file, line and
//! field.

use std::ops::Range;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// One step of a field path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    /// A key.
    Key(String),
    /// An index into an array.
    Index(usize),
}

/// Formats a path as `copters[1].position`.
pub fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// 1-based line and column of byte `offset` in `src`.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
    (line, col)
}

/// The span of the value at `path` (or of the nearest existing ancestor).
pub fn span_of(src: &str, path: &[Seg]) -> Option<Range<usize>> {
    let doc = DeTable::parse(src).ok()?;
    let mut span = doc.span();
    let mut table: Option<&DeTable<'_>> = Some(doc.get_ref());
    let mut value: Option<&Spanned<DeValue<'_>>> = None;
    for seg in path {
        let next = match (seg, table, value) {
            (Seg::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref().as_ref() == k.as_str())
                .map(|(key, v)| (key.span(), v)),
            (Seg::Index(i), _, Some(v)) => match v.get_ref() {
                DeValue::Array(a) => a.get(*i).map(|item| (item.span(), item)),
                _ => None,
            },
            _ => None,
        };
        let Some((key_span, v)) = next else { break };
        span = if matches!(seg, Seg::Key(_)) {
            key_span
        } else {
            v.span()
        };
        value = Some(v);
        table = match v.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    Some(span)
}

/// The path of the innermost field whose key or value contains byte `offset`.
pub fn path_at(src: &str, offset: usize) -> Vec<Seg> {
    let Ok(doc) = DeTable::parse(src) else {
        return Vec::new();
    };
    let mut path = Vec::new();
    if !walk_table(doc.get_ref(), offset, &mut path) {
        path.clear();
    }
    path
}

fn contains(span: &Range<usize>, offset: usize) -> bool {
    span.start <= offset && offset < span.end.max(span.start + 1)
}

// Arrays of tables carry only their header's span, so the search descends into every child
// rather than only into spans that contain the offset.
fn walk_table(t: &DeTable<'_>, offset: usize, path: &mut Vec<Seg>) -> bool {
    for (key, value) in t.iter() {
        path.push(Seg::Key(key.get_ref().to_string()));
        if contains(&key.span(), offset) || walk_value(value, offset, path) {
            return true;
        }
        path.pop();
    }
    false
}

fn walk_value(v: &Spanned<DeValue<'_>>, offset: usize, path: &mut Vec<Seg>) -> bool {
    match v.get_ref() {
        DeValue::Table(t) => walk_table(t, offset, path),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                if walk_value(item, offset, path) {
                    return true;
                }
                path.pop();
            }
            contains(&v.span(), offset)
        }
        _ => contains(&v.span(), offset),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "name = \"x\"\n[[copters]]\nid = \"a\"\nposition = [1.0, 2.0]\n\n[[copters]]\nid = \"b\"\nposition = [9.0, 2.0]\n";

    #[test]
    fn finds_fields_by_path_and_offset() {
        let path = [
            Seg::Key("copters".into()),
            Seg::Index(1),
            Seg::Key("position".into()),
        ];
        let span = span_of(SRC, &path).unwrap();
        assert_eq!(line_col(SRC, span.start), (8, 1));
        assert_eq!(path_string(&path), "copters[1].position");
        let offset = SRC.find("9.0").unwrap();
        assert_eq!(path_string(&path_at(SRC, offset)), "copters[1].position[0]");
    }
}
