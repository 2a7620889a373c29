//! `telesync urdf`: what a URDF holds, as telesync reads it: the tree of links and joints,
//! each chain from a root to a leaf with its joints and whether it has forward dynamics, and
//! what was ignored.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::{json, Map, Value};
use telesync_core::{Joint, JointKind};
use telesync_urdf::{LoadOptions, Loaded, Urdf};

/// Chains analysed at most: a tree with more leaves is summarized.
pub const MAX_CHAINS: usize = 256;
/// Deepest indentation of the printed tree; deeper links show their depth instead.
const MAX_INDENT: usize = 24;

#[derive(Args)]
pub struct UrdfArgs {
    /// URDF file.
    urdf: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// One chain from a root to a leaf link.
pub struct Chain {
    pub root: String,
    pub tool: String,
    /// The model, or why it could not be built.
    pub loaded: Result<Loaded, String>,
    /// `Ok` if forward dynamics is defined, or why not.
    pub dynamics: Result<(), String>,
}

/// The chains to the leaves that have a moving joint above them, and the leaves that are fixed
/// to their root: the first [`MAX_CHAINS`] leaves.
pub fn chains(urdf: &Urdf) -> (Vec<Chain>, Vec<String>) {
    let mut chains = Vec::new();
    let mut fixed = Vec::new();
    for leaf in urdf.leaves() {
        if chains.len() + fixed.len() == MAX_CHAINS {
            break;
        }
        let Ok((path, root)) = urdf.path(&leaf.name, None) else {
            continue;
        };
        if !path.iter().any(|j| j.kind.moves()) {
            fixed.push(leaf.name.clone());
            continue;
        }
        let loaded = urdf
            .chain(&LoadOptions::tool(leaf.name.as_str()))
            .map_err(|e| e.to_string());
        let dynamics = match &loaded {
            Ok(loaded) => loaded.check_dynamics().map_err(|e| e.to_string()),
            Err(e) => Err(e.clone()),
        };
        chains.push(Chain {
            root,
            tool: leaf.name.clone(),
            loaded,
            dynamics,
        });
    }
    (chains, fixed)
}

fn kind(joint: &Joint) -> &'static str {
    match joint.kind {
        JointKind::Revolute { continuous: false } => "revolute",
        JointKind::Revolute { continuous: true } => "continuous",
        JointKind::Prismatic => "prismatic",
    }
}

/// Each ignored element once: count, first line and reason.
fn ignored(urdf: &Urdf) -> Vec<(String, usize, u32, &'static str)> {
    let mut by_element: BTreeMap<(String, &'static str), (usize, u32)> = BTreeMap::new();
    for item in &urdf.ignored {
        let entry = by_element
            .entry((item.element.clone(), item.reason))
            .or_insert((0, item.line));
        entry.0 += 1;
    }
    let mut rows: Vec<_> = by_element
        .into_iter()
        .map(|((element, reason), (count, line))| (element, count, line, reason))
        .collect();
    rows.sort_by_key(|r| r.2);
    rows
}

fn link_mass(urdf: &Urdf, name: &str) -> f64 {
    urdf.link(name)
        .and_then(|l| l.inertial.as_ref())
        .map_or(0.0, |i| i.mass)
}

/// The tree, depth first, without recursion (a tree may be as deep as it has links).
fn tree_lines(urdf: &Urdf) -> Vec<String> {
    let children = urdf.children();
    let link_index: std::collections::HashMap<&str, usize> = urdf
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let mut lines = Vec::new();
    let mut stack: Vec<(usize, usize)> = urdf
        .roots()
        .iter()
        .rev()
        .map(|r| (link_index[r.name.as_str()], 0))
        .collect();
    while let Some((link, depth)) = stack.pop() {
        let name = &urdf.links[link].name;
        let indent = if depth <= MAX_INDENT {
            "  ".repeat(depth)
        } else {
            format!("{}[depth {depth}] ", "  ".repeat(MAX_INDENT))
        };
        let above = urdf
            .parent_joint(name)
            .map(|j| format!("{} ({}) → ", j.name, j.kind.name()))
            .unwrap_or_default();
        let mass = link_mass(urdf, name);
        let mass = if mass > 0.0 {
            format!("  {mass} kg")
        } else {
            "  (frame)".into()
        };
        lines.push(format!("{indent}{above}{name}{mass}"));
        for joint in children[link].iter().rev() {
            stack.push((link_index[joint.child.as_str()], depth + 1));
        }
    }
    lines
}

fn limit(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "none".into()
    }
}

fn print_text(urdf: &Urdf, chains: &[Chain], fixed: &[String]) {
    crate::outln!(
        "robot `{}` ({}): {} links, {} joints",
        urdf.name,
        urdf.file.display(),
        urdf.links.len(),
        urdf.joints.len()
    );
    crate::outln!("\ntree (joint (type) → link, mass):");
    for line in tree_lines(urdf) {
        crate::outln!("  {line}");
    }
    crate::outln!("\nchains (root → tool):");
    for chain in chains {
        match &chain.loaded {
            Err(e) => crate::outln!("  {} → {}: not loadable: {e}", chain.root, chain.tool),
            Ok(loaded) => {
                let model = &loaded.model;
                crate::outln!(
                    "  {} → {}: {} moving joints, {} kg moved",
                    chain.root,
                    chain.tool,
                    model.dof(),
                    model.total_mass()
                );
                crate::outln!(
                    "    {:<28} {:<11} {:>10} {:>10} {:>9} {:>9} {:>14}",
                    "joint",
                    "type",
                    "lower",
                    "upper",
                    "effort",
                    "velocity",
                    "rotor inertia"
                );
                for j in &model.joints {
                    crate::outln!(
                        "    {:<28} {:<11} {:>10} {:>10} {:>9} {:>9} {:>14}",
                        j.name,
                        kind(j),
                        limit(j.limits.lower),
                        limit(j.limits.upper),
                        limit(j.limits.effort),
                        limit(j.limits.velocity),
                        j.armature
                    );
                }
                match &chain.dynamics {
                    Ok(()) => crate::outln!("    forward dynamics: yes"),
                    Err(e) => crate::outln!("    forward dynamics: no: {e}"),
                }
            }
        }
    }
    if chains.len() + fixed.len() == MAX_CHAINS {
        crate::outln!("  (the first {MAX_CHAINS} leaves only)");
    }
    if !fixed.is_empty() {
        crate::outln!("  frames fixed to their root: {}", fixed.join(", "));
    }
    let ignored = ignored(urdf);
    if !ignored.is_empty() {
        crate::outln!("\nignored (they do not change the dynamics):");
        for (element, count, line, reason) in ignored {
            crate::outln!("  <{element}> ×{count} (first at line {line}): {reason}");
        }
    }
    if !urdf.warnings.is_empty() {
        crate::outln!("\nwarnings:");
        for warning in &urdf.warnings {
            crate::outln!("  {warning}");
        }
    }
}

/// A joint's limits as JSON: infinite limits (none) are left out.
fn joint_json(j: &Joint) -> Value {
    let mut out = Map::new();
    out.insert("name".into(), json!(j.name));
    out.insert("type".into(), json!(kind(j)));
    for (key, value) in [
        ("lower", j.limits.lower),
        ("upper", j.limits.upper),
        ("effort", j.limits.effort),
        ("velocity", j.limits.velocity),
    ] {
        if value.is_finite() {
            out.insert(key.into(), json!(value));
        }
    }
    out.insert("rotor_inertia".into(), json!(j.armature));
    out.insert("damping".into(), json!(j.damping));
    Value::Object(out)
}

fn to_json(urdf: &Urdf, chains: &[Chain], fixed: &[String]) -> Value {
    let chains: Vec<Value> = chains
        .iter()
        .map(|c| {
            let mut out = Map::new();
            out.insert("root".into(), json!(c.root));
            out.insert("tool".into(), json!(c.tool));
            match &c.loaded {
                Ok(loaded) => {
                    let model = &loaded.model;
                    out.insert("moving_joints".into(), json!(model.dof()));
                    out.insert("moving_mass_kg".into(), json!(model.total_mass()));
                    let joints: Vec<Value> = model.joints.iter().map(joint_json).collect();
                    out.insert("joints".into(), json!(joints));
                }
                Err(e) => {
                    out.insert("error".into(), json!(e));
                }
            }
            out.insert("forward_dynamics".into(), json!(c.dynamics.is_ok()));
            if let (Ok(_), Err(e)) = (&c.loaded, &c.dynamics) {
                out.insert("forward_dynamics_error".into(), json!(e));
            }
            Value::Object(out)
        })
        .collect();
    json!({
        "robot": urdf.name,
        "file": urdf.file.display().to_string(),
        "links": urdf.links.iter().map(|l| {
            let mut link = Map::new();
            link.insert("name".into(), json!(l.name));
            link.insert("line".into(), json!(l.line));
            link.insert("mass_kg".into(), json!(link_mass(urdf, &l.name)));
            if let Some(joint) = urdf.parent_joint(&l.name) {
                link.insert("parent_joint".into(), json!(joint.name));
            }
            Value::Object(link)
        }).collect::<Vec<_>>(),
        "joints": urdf.joints.iter().map(|j| json!({
            "name": j.name,
            "line": j.line,
            "type": j.kind.name(),
            "parent": j.parent,
            "child": j.child,
        })).collect::<Vec<_>>(),
        "chains": chains,
        "fixed_frames": fixed,
        "ignored": ignored(urdf).into_iter().map(|(element, count, line, reason)| json!({
            "element": element,
            "count": count,
            "first_line": line,
            "reason": reason,
        })).collect::<Vec<_>>(),
        "warnings": urdf.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
    })
}

pub fn urdf(args: &UrdfArgs) -> Result<()> {
    let urdf = Urdf::read_file(&args.urdf)?;
    let (chains, fixed) = chains(&urdf);
    if args.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&to_json(&urdf, &chains, &fixed))?
        );
    } else {
        print_text(&urdf, &chains, &fixed);
    }
    Ok(())
}
