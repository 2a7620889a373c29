//! Line numbers of URDF elements, from a roxmltree parse of the same text.

use roxmltree::{Document, Node};

/// The parsed document, for looking up where elements stand.
pub(crate) struct Source<'a> {
    pub doc: Document<'a>,
}

impl<'a> Source<'a> {
    /// The 1-based line of a node.
    pub fn line(&self, node: Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    /// The first top-level element `<tag name="name">`.
    pub fn named(&self, tag: &str, name: &str) -> Option<Node<'_, 'a>> {
        self.doc
            .root_element()
            .children()
            .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
    }

    /// Line of `<tag name=…>` and, when `path` is given, of its descendant along `path`.
    pub fn line_of(&self, tag: &str, name: &str, path: &[&str]) -> u32 {
        let Some(mut node) = self.named(tag, name) else {
            return 1;
        };
        for step in path {
            match node.children().find(|c| c.has_tag_name(*step)) {
                Some(child) => node = child,
                None => break,
            }
        }
        self.line(node)
    }

    /// Whether `<tag name=…>` has a child element `child`.
    pub fn has_child(&self, tag: &str, name: &str, child: &str) -> bool {
        self.named(tag, name)
            .is_some_and(|n| n.children().any(|c| c.has_tag_name(child)))
    }
}
