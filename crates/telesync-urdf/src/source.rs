//! The URDF text as an XML tree, with the bounds checked before anything reads it, line numbers
//! of its elements, and attribute values read as numbers with errors naming file and line.

use std::path::Path;

use roxmltree::{Document, Node};

use crate::UrdfError;

/// Largest URDF accepted (bytes): real descriptions are well under a megabyte.
pub const MAX_BYTES: u64 = 16 << 20;
/// Deepest nesting of elements accepted: a URDF nests five or six (robot, link, visual,
/// geometry, mesh); XML tools that recurse on depth overflow their stack on deep files.
pub const MAX_DEPTH: usize = 256;

/// The parsed document, for reading elements and saying where they stand.
pub(crate) struct Source<'a> {
    pub doc: Document<'a>,
    pub file: &'a Path,
    /// Byte offset of the start of each line.
    line_starts: Vec<usize>,
}

impl<'a> Source<'a> {
    /// Parses `text` (roxmltree's parser is iterative and linear in the depth), then refuses a
    /// text over [`MAX_BYTES`] or nested deeper than [`MAX_DEPTH`].
    pub fn parse(text: &'a str, file: &'a Path) -> Result<Self, UrdfError> {
        if text.len() as u64 > MAX_BYTES {
            return Err(UrdfError::TooLarge {
                file: file.to_path_buf(),
                bytes: text.len() as u64,
                limit: MAX_BYTES,
            });
        }
        let doc = Document::parse(text).map_err(|e| {
            let pos = e.pos();
            // roxmltree's messages end in "at line:column", which the error already leads with.
            let message = e.to_string().replace(&format!(" at {pos}"), "");
            UrdfError::Xml {
                file: file.to_path_buf(),
                line: pos.row,
                column: pos.col,
                message,
            }
        })?;
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        let source = Self {
            doc,
            file,
            line_starts,
        };
        source.check_depth()?;
        Ok(source)
    }

    fn check_depth(&self) -> Result<(), UrdfError> {
        let mut depth = vec![0usize; self.doc.descendants().count() + 1];
        for node in self.doc.descendants().filter(|n| n.is_element()) {
            let d = node.parent().map_or(0, |p| depth[p.id().get_usize()]) + 1;
            if d > MAX_DEPTH {
                return Err(UrdfError::TooDeep {
                    file: self.file.to_path_buf(),
                    line: self.line(node),
                    element: node.tag_name().name().to_string(),
                    limit: MAX_DEPTH,
                });
            }
            depth[node.id().get_usize()] = d;
        }
        Ok(())
    }

    /// The 1-based line of a node.
    pub fn line(&self, node: Node) -> u32 {
        let offset = node.range().start;
        self.line_starts.partition_point(|&start| start <= offset) as u32
    }

    /// An error about `node` in words.
    pub fn error(&self, node: Node, message: impl Into<String>) -> UrdfError {
        UrdfError::Element {
            file: self.file.to_path_buf(),
            line: self.line(node),
            element: node.tag_name().name().to_string(),
            message: message.into(),
        }
    }

    /// A required attribute, as text.
    pub fn required<'n>(
        &self,
        node: Node<'n, 'a>,
        attribute: &str,
        expected: &'static str,
    ) -> Result<&'n str, UrdfError> {
        node.attribute(attribute)
            .ok_or_else(|| UrdfError::MissingAttribute {
                file: self.file.to_path_buf(),
                line: self.line(node),
                element: node.tag_name().name().to_string(),
                attribute: attribute.to_string(),
                expected,
            })
    }

    /// `N` finite numbers separated by white space in `attribute`; `default` if it is absent
    /// (required if `default` is `None`). `ok` says which values are in range.
    pub fn numbers<const N: usize>(
        &self,
        node: Node,
        attribute: &str,
        default: Option<[f64; N]>,
        ok: impl Fn(f64) -> bool,
        expected: &'static str,
    ) -> Result<[f64; N], UrdfError> {
        let text = match (node.attribute(attribute), default) {
            (None, Some(value)) => return Ok(value),
            (None, None) => self.required(node, attribute, expected)?,
            (Some(text), _) => text,
        };
        let bad = || UrdfError::BadAttribute {
            file: self.file.to_path_buf(),
            line: self.line(node),
            element: node.tag_name().name().to_string(),
            attribute: attribute.to_string(),
            value: text.to_string(),
            expected,
        };
        let mut values = [0.0; N];
        let mut words = text.split_whitespace();
        for value in &mut values {
            *value = words
                .next()
                .and_then(|w| w.parse::<f64>().ok())
                .filter(|v| v.is_finite() && ok(*v))
                .ok_or_else(bad)?;
        }
        if words.next().is_some() {
            return Err(bad());
        }
        Ok(values)
    }

    /// One finite number in `attribute`, `None` if absent.
    pub fn number(
        &self,
        node: Node,
        attribute: &str,
        ok: impl Fn(f64) -> bool,
        expected: &'static str,
    ) -> Result<Option<f64>, UrdfError> {
        if node.attribute(attribute).is_none() {
            return Ok(None);
        }
        self.numbers::<1>(node, attribute, None, ok, expected)
            .map(|[v]| Some(v))
    }
}

/// Element children of `node`.
pub(crate) fn elements<'a, 'input>(
    node: Node<'a, 'input>,
) -> impl Iterator<Item = Node<'a, 'input>> {
    node.children().filter(|c| c.is_element())
}

/// The first child element named `tag`.
pub(crate) fn child<'a, 'input>(node: Node<'a, 'input>, tag: &str) -> Option<Node<'a, 'input>> {
    elements(node).find(|c| c.tag_name().name() == tag)
}
