//! The URDF's links as a tree: roots, leaves, children, and the path from a base to a tool.

use crate::description::{Link, Urdf, UrdfJoint};
use crate::UrdfError;

impl Urdf {
    /// The link named `name`.
    pub fn link(&self, name: &str) -> Option<&Link> {
        self.link_index.get(name).map(|&i| &self.links[i])
    }

    /// The joint above link `name` (none for a root).
    pub fn parent_joint(&self, link: &str) -> Option<&UrdfJoint> {
        self.parent_joint.get(link).map(|&j| &self.joints[j])
    }

    /// The joints below each link, in file order: `children[i]` for `links[i]`.
    pub fn children(&self) -> Vec<Vec<&UrdfJoint>> {
        let mut children = vec![Vec::new(); self.links.len()];
        for joint in &self.joints {
            children[self.link_index[&joint.parent]].push(joint);
        }
        children
    }

    /// Links no joint has as child, in file order.
    pub fn roots(&self) -> Vec<&Link> {
        self.links
            .iter()
            .filter(|l| !self.parent_joint.contains_key(&l.name))
            .collect()
    }

    /// Links no joint has as parent (chain ends), in file order.
    pub fn leaves(&self) -> Vec<&Link> {
        let children = self.children();
        self.links
            .iter()
            .zip(&children)
            .filter(|(_, c)| c.is_empty())
            .map(|(l, _)| l)
            .collect()
    }

    /// The joints from `base` (the tool's root if `None`) down to `tool`, and the base's name.
    pub fn path(
        &self,
        tool: &str,
        base: Option<&str>,
    ) -> Result<(Vec<&UrdfJoint>, String), UrdfError> {
        let missing = |link: &str, role| UrdfError::MissingLink {
            file: self.file.clone(),
            link: link.to_string(),
            role,
            available: self
                .links
                .iter()
                .map(|l| l.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        };
        if self.link(tool).is_none() {
            return Err(missing(tool, "tool"));
        }
        if let Some(base) = base {
            if self.link(base).is_none() {
                return Err(missing(base, "base"));
            }
        }
        let mut path = Vec::new();
        let mut link = tool;
        while base != Some(link) {
            match self.parent_joint(link) {
                Some(joint) => {
                    path.push(joint);
                    link = &joint.parent;
                }
                None if base.is_none() => break,
                None => {
                    return Err(UrdfError::Chain {
                        file: self.file.clone(),
                        line: self.link(link).map_or(1, |l| l.line),
                        message: format!(
                            "no chain from base `{}` to tool `{tool}`: going up from the tool ends at `{link}`, on another branch",
                            base.unwrap_or("")
                        ),
                    });
                }
            }
        }
        path.reverse();
        Ok((path, link.to_string()))
    }
}
