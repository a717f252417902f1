//! Loading a URDF's kinematic tree, or one chain of it, with urdf-rs.
//!
//! Revolute, continuous, prismatic and fixed joints are supported. The whole
//! tree is loaded in Pinocchio's joint order (depth first from the root, a
//! link's child joints in the byte order of their names, as Pinocchio's URDF
//! reader visits them), so a configuration means the same joint values in
//! both. A mimic joint is loaded as a joint of its own, as Pinocchio does
//! with `mimic=False`. Floating and planar joints are refused where they
//! are loaded; off a chosen chain they are ignored.

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::Path;

use super::{JointKind, Limits, Model, ModelBuilder};
use crate::error::{name_list, short, Error, Result};
use crate::spatial::SE3;

/// A joint that carries a URDF's root link, for robots whose base moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloatingBase {
    /// Six degrees of freedom ([`JointKind::FreeFlyer`]): humanoids,
    /// quadrupeds, drones.
    Free,
    /// Motion in the world's x-y plane ([`JointKind::Planar`]): mobile bases.
    Planar,
}

/// The name of the world frame when a floating base is added (Pinocchio's).
pub const WORLD_FRAME: &str = "universe";
/// The name of the joint that carries the root link (Pinocchio's).
pub const ROOT_JOINT: &str = "root_joint";

/// What of a URDF tree to load. The default: the whole tree, fixed base,
/// mimic joints following their master.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UrdfOptions {
    /// Base link; the tree's root when `None`.
    pub base: Option<String>,
    /// Tip link: the chain from `base` to it is loaded. `None` loads the
    /// whole tree below `base`; its tip is then its one leaf link, or, when
    /// it branches, the last leaf in joint order (name the frame you mean).
    pub tip: Option<String>,
    /// A joint between the world and the root link (named [`ROOT_JOINT`];
    /// the world frame is [`WORLD_FRAME`]); `None`: the root is fixed.
    /// Only with the whole tree (no `base`/`tip`).
    pub floating_base: Option<FloatingBase>,
    /// Mimic joints follow their master (no entry of their own in `q`, as
    /// Pinocchio's `mimic=True`); `false` loads them as joints of their own.
    pub mimic: bool,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        Self { base: None, tip: None, floating_base: None, mimic: true }
    }
}

impl Model {
    /// Loads the tree below `base` of a URDF file, or the chain from `base`
    /// to `tip` when a tip is given.
    pub fn from_urdf_file(path: impl AsRef<Path>, options: &UrdfOptions) -> Result<Model> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::Urdf(format!("cannot read '{}': {e}", path.display())))?;
        Self::from_urdf_str(&text, options)
    }

    /// Loads the tree below `base` of URDF text, or the chain from `base`
    /// to `tip` when a tip is given.
    pub fn from_urdf_str(text: &str, options: &UrdfOptions) -> Result<Model> {
        super::xml_guard::check(text)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| parse_error(text, &e.to_string()))?;
        let tree = Tree::new(&robot)?;
        if options.floating_base.is_some() && (options.base.is_some() || options.tip.is_some()) {
            return Err(Error::invalid(
                "floating_base",
                "a floating base carries the whole tree: pass it without base and tip (cut a chain from the \
                 loaded model with model.chain(base, tip))",
            ));
        }
        match options.tip {
            Some(_) => tree.chain(options),
            None => tree.whole(options),
        }
    }
}

/// The URDF reader's message with the first line holding the value it
/// quotes (the URDF reader reports values, not positions; malformed XML was
/// already refused with its position by the guard).
fn parse_error(text: &str, message: &str) -> Error {
    let at = quoted_value(message)
        .and_then(|v| text.lines().position(|l| l.contains(&format!("\"{v}\""))))
        .map(|line| format!("line {}", line + 1));
    match at {
        Some(at) => Error::Urdf(format!("cannot parse the XML ({at}): {}", short(message))),
        None => Error::Urdf(format!("cannot parse the XML: {}", short(message))),
    }
}

/// The value a URDF reader message quotes: `foo` in "unknown variant `foo`",
/// `1 2` in "... found 2 for [1 2]".
fn quoted_value(message: &str) -> Option<&str> {
    let between = |open: char, close: char| {
        let start = message.find(open)? + open.len_utf8();
        let len = message[start..].find(close)?;
        Some(&message[start..start + len])
    };
    between('`', '`').or_else(|| between('[', ']')).filter(|v| !v.is_empty())
}

struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    /// child link -> index of its parent joint
    parent_of: HashMap<&'a str, usize>,
    /// parent link -> indices of its child joints, in file order
    children: HashMap<&'a str, Vec<usize>>,
    links: Vec<&'a str>,
}

impl<'a> Tree<'a> {
    fn new(robot: &'a urdf_rs::Robot) -> Result<Self> {
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        let mut known = HashSet::with_capacity(links.len());
        for l in &links {
            if !known.insert(*l) {
                return Err(Error::Urdf(format!("link '{}' is defined twice; link names must be unique", short(l))));
            }
        }
        let mut joint_names = HashSet::with_capacity(robot.joints.len());
        let mut parent_of = HashMap::new();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if !joint_names.insert(j.name.as_str()) {
                return Err(Error::Urdf(format!(
                    "joint '{}' is defined twice; joint names must be unique",
                    short(&j.name)
                )));
            }
            for end in [&j.parent.link, &j.child.link] {
                if !known.contains(end.as_str()) {
                    let names: Vec<String> = links.iter().map(|s| s.to_string()).collect();
                    return Err(Error::Urdf(format!(
                        "joint '{}' refers to link '{}', which is not defined; links: {}",
                        short(&j.name),
                        short(end),
                        name_list(&names)
                    )));
                }
            }
            if let Some(&other) = parent_of.get(j.child.link.as_str()) {
                let other: &urdf_rs::Joint = &robot.joints[other];
                return Err(Error::Urdf(format!(
                    "link '{}' is the child of both '{}' and '{}'; a URDF must be a tree",
                    short(&j.child.link),
                    short(&other.name),
                    short(&j.name)
                )));
            }
            parent_of.insert(j.child.link.as_str(), i);
            children.entry(j.parent.link.as_str()).or_default().push(i);
        }
        let tree = Self { robot, parent_of, children, links };
        tree.check_acyclic()?;
        Ok(tree)
    }

    /// Refuses joints that form a cycle. Each link has at most one parent
    /// joint, so following parents from any link either ends at a root or
    /// comes back to a link of the same walk; every link is walked once.
    fn check_acyclic(&self) -> Result<()> {
        // 0: not seen, 1: on the current walk, 2: leads to a root
        let mut state: HashMap<&str, u8> = HashMap::with_capacity(self.links.len());
        for &start in &self.links {
            let mut walk: Vec<&str> = Vec::new();
            let mut link = start;
            loop {
                match state.get(link).copied().unwrap_or(0) {
                    2 => break,
                    1 => {
                        let from = walk.iter().position(|l| *l == link).unwrap_or(0);
                        let cycle: Vec<String> = walk[from..].iter().map(|l| short(l)).collect();
                        return Err(Error::Urdf(format!(
                            "the joints form a cycle through links {} -> {}; a URDF must be a tree",
                            cycle.join(" -> "),
                            short(link)
                        )));
                    }
                    _ => {}
                }
                state.insert(link, 1);
                walk.push(link);
                match self.parent_of.get(link) {
                    Some(&j) => link = self.robot.joints[j].parent.link.as_str(),
                    None => break,
                }
            }
            for l in walk {
                state.insert(l, 2);
            }
        }
        Ok(())
    }

    fn unknown(&self, kind: &'static str, name: &str) -> Error {
        Error::UnknownName {
            kind,
            name: name.to_string(),
            available: self.links.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn root(&self) -> Result<&'a str> {
        let roots: Vec<&str> = self.links.iter().copied().filter(|l| !self.parent_of.contains_key(l)).collect();
        match roots.as_slice() {
            [one] => Ok(one),
            [] => Err(Error::Urdf("the URDF has no links; a robot needs at least one <link name=\"...\"/>".into())),
            many => Err(Error::Urdf(format!("several root links ({}); pass base= to choose one", many.join(", ")))),
        }
    }

    /// Links below `base` with no child joints.
    fn leaves_below(&self, base: &'a str) -> Vec<&'a str> {
        let mut leaves = Vec::new();
        let mut queue = VecDeque::from([base]);
        while let Some(link) = queue.pop_front() {
            match self.children.get(link) {
                Some(js) if !js.is_empty() => {
                    queue.extend(js.iter().map(|&j| self.robot.joints[j].child.link.as_str()))
                }
                _ => leaves.push(link),
            }
        }
        leaves
    }

    fn chain(&self, options: &UrdfOptions) -> Result<Model> {
        let base = match &options.base {
            Some(b) => *self.links.iter().find(|l| **l == b.as_str()).ok_or_else(|| self.unknown("base link", b))?,
            None => self.root()?,
        };
        let tip = match &options.tip {
            Some(t) => *self.links.iter().find(|l| **l == t.as_str()).ok_or_else(|| self.unknown("tip link", t))?,
            None => match self.leaves_below(base).as_slice() {
                [one] => *one,
                many => {
                    return Err(Error::InvalidParameter {
                        name: "tip".into(),
                        reason: format!(
                            "the tree below '{base}' has {} leaves; pass tip= with one of: {}",
                            many.len(),
                            many.join(", ")
                        ),
                    })
                }
            },
        };
        // Walk up from the tip to the base.
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            match self.parent_of.get(link) {
                Some(&j) => {
                    path.push(j);
                    link = self.robot.joints[j].parent.link.as_str();
                }
                None => {
                    return Err(Error::InvalidParameter {
                        name: "tip".into(),
                        reason: format!(
                            "link '{tip}' is not below base '{base}'; links below it: {}",
                            self.below(base).join(", ")
                        ),
                    })
                }
            }
        }
        path.reverse();

        let mut b = ModelBuilder::new(&self.robot.name, base);
        for &j in &path {
            self.add_joint(&mut b, &self.robot.joints[j])?;
            let moving = self.robot.joints[j].joint_type != urdf_rs::JointType::Fixed;
            if let (true, true, Some(m)) = (options.mimic, moving, &self.robot.joints[j].mimic) {
                let master = self.robot.joints.iter().position(|k| k.name == m.joint);
                if !master.is_some_and(|k| path.contains(&k)) {
                    return Err(Error::Urdf(format!(
                        "joint '{}' on the chain mimics '{}', which is off the chain; choose base/tip so that the \
                         chain holds both, or load mimic joints as joints of their own (mimic=False)",
                        self.robot.joints[j].name, m.joint
                    )));
                }
                b.mimic(&self.robot.joints[j].name, &m.joint, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            }
        }
        // Frames fixed to the chain but off it (a hand, a TCP, sensors).
        let mut queue: VecDeque<&str> = VecDeque::from([base]);
        queue.extend(path.iter().map(|&j| self.robot.joints[j].child.link.as_str()));
        let on_path: Vec<usize> = path.clone();
        while let Some(link) = queue.pop_front() {
            for &j in self.children.get(link).map(|v| v.as_slice()).unwrap_or(&[]) {
                let joint = &self.robot.joints[j];
                if on_path.contains(&j) || joint.joint_type != urdf_rs::JointType::Fixed {
                    continue;
                }
                b.frame(&joint.child.link, link, pose(&joint.origin))?;
                queue.push_back(joint.child.link.as_str());
            }
        }
        self.add_inertials(&mut b)?;
        b.build(tip)
    }

    /// The whole tree below `base` (the root when `None`), joints in
    /// Pinocchio's order: depth first, a link's child joints by name.
    fn whole(&self, options: &UrdfOptions) -> Result<Model> {
        let base = match options.base.as_deref() {
            Some(b) => *self.links.iter().find(|l| **l == b).ok_or_else(|| self.unknown("base link", b))?,
            None => self.root()?,
        };
        let mut b = match options.floating_base {
            None => ModelBuilder::new(&self.robot.name, base),
            Some(kind) => {
                if self.links.contains(&WORLD_FRAME) || self.robot.joints.iter().any(|j| j.name == ROOT_JOINT) {
                    return Err(Error::Urdf(format!(
                        "the URDF has a link '{WORLD_FRAME}' or a joint '{ROOT_JOINT}', the names a floating base \
                         takes; rename them to load it with a floating base"
                    )));
                }
                let kind = match kind {
                    FloatingBase::Free => JointKind::FreeFlyer,
                    FloatingBase::Planar => JointKind::Planar,
                };
                let mut b = ModelBuilder::new(&self.robot.name, WORLD_FRAME);
                b.base_joint(ROOT_JOINT, kind, WORLD_FRAME, base, SE3::identity(), Limits::none())?;
                if !self.links.contains(&ROOT_JOINT) {
                    b.frame(ROOT_JOINT, base, SE3::identity())?;
                }
                b
            }
        };
        let mut leaves: Vec<&str> = Vec::new();
        let mut added: Vec<usize> = Vec::new();
        // An explicit stack (depth first, children in name order): a deep
        // tree cannot overflow the call stack.
        let mut stack: Vec<&str> = vec![base];
        while let Some(link) = stack.pop() {
            let mut children: Vec<usize> = self.children.get(link).cloned().unwrap_or_default();
            if children.is_empty() {
                leaves.push(link);
            }
            children.sort_by(|&x, &y| self.robot.joints[x].name.as_bytes().cmp(self.robot.joints[y].name.as_bytes()));
            for &j in children.iter().rev() {
                stack.push(self.robot.joints[j].child.link.as_str());
            }
            // Each child is added when it is popped, after its parent link
            // and its elder siblings' subtrees.
            if link != base {
                if let Some(&j) = self.parent_of.get(link) {
                    self.add_joint(&mut b, &self.robot.joints[j])?;
                    added.push(j);
                    // every joint is a frame too, at its child link (as Pinocchio's
                    // JOINT and FIXED_JOINT frames), unless a link has its name
                    let name = self.robot.joints[j].name.as_str();
                    if !self.links.contains(&name) && b.has_frame(name).is_none() {
                        b.frame(name, link, SE3::identity())?;
                    }
                }
            }
        }
        if options.mimic {
            // A <mimic> on a fixed joint means nothing (the joint does not move).
            for j in added.iter().map(|&j| &self.robot.joints[j]) {
                if let (urdf_rs::JointType::Fixed, _) | (_, None) = (&j.joint_type, &j.mimic) {
                    continue;
                }
                if let Some(m) = &j.mimic {
                    let known = added.iter().any(|&k| self.robot.joints[k].name == m.joint);
                    if !known {
                        return Err(Error::Urdf(format!(
                            "joint '{}' mimics '{}', which is not a moving joint of the tree below '{base}'; \
                             load with mimic=False to make mimic joints joints of their own",
                            j.name, m.joint
                        )));
                    }
                    b.mimic(&j.name, &m.joint, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
                }
            }
        }
        self.add_inertials(&mut b)?;
        let tip = leaves.last().copied().unwrap_or(base);
        let mut model = b.build(tip)?;
        model.implicit_tip = leaves.len() > 1;
        Ok(model)
    }

    /// The `<inertial>` mass and centre of mass of every link the builder
    /// has (links without one, or with zero mass, add nothing).
    fn add_inertials(&self, b: &mut ModelBuilder) -> Result<()> {
        for link in &self.robot.links {
            let m = link.inertial.mass.value;
            if m == 0.0 || b.has_frame(&link.name).is_none() {
                continue;
            }
            b.inertial(&link.name, m, link.inertial.origin.xyz.0).map_err(|e| Error::Urdf(format!("{e}")))?;
        }
        Ok(())
    }

    fn below(&self, base: &'a str) -> Vec<&'a str> {
        let mut out = Vec::new();
        let mut queue = VecDeque::from([base]);
        while let Some(link) = queue.pop_front() {
            out.push(link);
            if let Some(js) = self.children.get(link) {
                queue.extend(js.iter().map(|&j| self.robot.joints[j].child.link.as_str()));
            }
        }
        out
    }

    fn add_joint(&self, b: &mut ModelBuilder, j: &urdf_rs::Joint) -> Result<()> {
        use urdf_rs::JointType as T;
        let origin = pose(&j.origin);
        let (parent, child) = (j.parent.link.as_str(), j.child.link.as_str());
        let kind = match &j.joint_type {
            T::Fixed => {
                b.frame(child, parent, origin)?;
                return Ok(());
            }
            T::Revolute => JointKind::Revolute,
            T::Continuous => JointKind::Continuous,
            T::Prismatic => JointKind::Prismatic,
            other => {
                return Err(Error::Urdf(format!(
                    "joint '{}' is of type {other:?}, which is not supported in a URDF; \
                     supported: revolute, continuous, prismatic, fixed (give a floating or mobile base \
                     when loading instead)",
                    j.name
                )))
            }
        };
        let l = &j.limit;
        let positive_or_inf = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        let limits = Limits {
            lower: l.lower,
            upper: l.upper,
            velocity: positive_or_inf(l.velocity),
            effort: positive_or_inf(l.effort),
        };
        let ordered = l.lower.partial_cmp(&l.upper) == Some(std::cmp::Ordering::Less);
        if kind != JointKind::Continuous && !ordered {
            return Err(Error::Urdf(format!(
                "joint '{}' ({}) has <limit lower=\"{}\" upper=\"{}\">; a {} joint needs lower < upper \
                 (use type=\"continuous\" for a joint without limits)",
                j.name,
                kind.name(),
                l.lower,
                l.upper,
                kind.name()
            )));
        }
        b.joint(&j.name, kind, parent, child, origin, j.axis.xyz.0, limits)
            .map_err(|e| Error::Urdf(format!("joint '{}': {e}", j.name)))?;
        Ok(())
    }
}

fn pose(p: &urdf_rs::Pose) -> SE3 {
    SE3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}
