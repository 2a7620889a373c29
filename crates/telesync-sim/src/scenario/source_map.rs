//! Where each key of a scenario is written: the lines of errors found after parsing.
//!
//! The TOML reader keeps the span ([`toml::Spanned`]) of every key and value of the document;
//! a key path (`controller.period_s`, `obstacles[0].path[2]`) finds the line of a key, of one
//! entry of an array, or, for a key left out, of its table's header.

use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// One step of a path into the document: a key of a table or an index into an array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

impl<'a> From<&'a str> for Segment<'a> {
    fn from(key: &'a str) -> Self {
        Segment::Key(key)
    }
}

impl From<usize> for Segment<'_> {
    fn from(index: usize) -> Self {
        Segment::Index(index)
    }
}

/// The spans of a scenario's text.
pub struct SourceMap<'i> {
    text: &'i str,
    root: Option<Spanned<DeTable<'i>>>,
}

impl<'i> SourceMap<'i> {
    /// The spans of `text` (no spans if it is not TOML: every line is then unknown).
    pub fn new(text: &'i str) -> Self {
        Self {
            text,
            root: DeTable::parse(text).ok(),
        }
    }

    /// The 1-based line of the byte offset `at`.
    pub fn line_at(text: &str, at: usize) -> usize {
        text[..at.min(text.len())].matches('\n').count() + 1
    }

    /// The line of a key path such as `controller.period_s` or `obstacles[0].path[2]`: of the
    /// deepest part of it written in the document.
    pub fn line_of(&self, key: &str) -> Option<usize> {
        self.line(&segments(key))
    }

    /// The line of the deepest element of `path` found in the document.
    pub fn line(&self, path: &[Segment]) -> Option<usize> {
        self.span(path)
            .map(|span| Self::line_at(self.text, span.start))
    }

    fn span(&self, path: &[Segment]) -> Option<Range<usize>> {
        let root = self.root.as_ref()?;
        let (first, rest) = path.split_first()?;
        let Segment::Key(key) = first else {
            return None;
        };
        let (key, mut value) = root.get_ref().get_key_value(*key)?;
        let mut best = key.span();
        for segment in rest {
            let next = match (*segment, value.get_ref()) {
                (Segment::Key(k), DeValue::Table(table)) => {
                    table.get_key_value(k).map(|(k, v)| (k.span(), v))
                }
                (Segment::Index(i), DeValue::Array(array)) => array.get(i).map(|v| (v.span(), v)),
                _ => None,
            };
            match next {
                Some((span, v)) => {
                    best = span;
                    value = v;
                }
                // A key left out: the line of the deepest part present.
                None => break,
            }
        }
        Some(best)
    }
}

/// The segments of a key path: `obstacles[0].path[2]` → obstacles, 0, path, 2.
pub fn segments(key: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let mut pieces = part.split('[');
        if let Some(name) = pieces.next().filter(|name| !name.is_empty()) {
            out.push(Segment::Key(name));
        }
        for index in pieces {
            if let Ok(i) = index.trim_end_matches(']').parse() {
                out.push(Segment::Index(i));
            }
        }
    }
    out
}
