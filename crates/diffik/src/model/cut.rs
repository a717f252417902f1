//! Cutting one serial chain out of a tree.

use super::{Frame, FrameId, Joint, Layout, Model, Topology};
use crate::error::{Error, Result};

impl Model {
    /// The joints of the chain from frame `base` to frame `tip`, in joint
    /// order: those that move `tip` but not `base`. `base` must be `tip`'s
    /// ancestor (the model's base frame, or a frame on `tip`'s path).
    pub fn chain_joints(&self, base: &str, tip: &str) -> Result<Vec<usize>> {
        let (b, t) = (self.frame_id(base)?, self.frame_id(tip)?);
        let below = self.frame_support(t);
        let above = self.frame_support(b);
        if above.len() > below.len() || below[..above.len()] != *above {
            return Err(Error::invalid(
                "base",
                format!(
                    "frame '{base}' is not on the path from the base to '{tip}'; a chain runs from a frame \
                     to one below it (the path to '{tip}' passes {})",
                    self.path_names(t)
                ),
            ));
        }
        Ok(below[above.len()..].to_vec())
    }

    /// The serial chain from frame `base` to frame `tip` as a model of its
    /// own (Pinocchio would build it from the same URDF with that base and
    /// tip): its joints are [`Model::chain_joints`], in that order, its base
    /// frame `base`, its tip `tip`; the frames kept are those the chain's
    /// joints carry, and those fixed to `base`. Poses are in `base`'s frame.
    pub fn chain(&self, base: &str, tip: &str) -> Result<Model> {
        let joints = self.chain_joints(base, tip)?;
        let b = self.frame_id(base)?;
        let base_frame = &self.frames[b.0];
        let from_base = base_frame.offset.inverse();
        let mut index = vec![None; self.joints.len()];
        for (k, &j) in joints.iter().enumerate() {
            index[j] = Some(k);
        }
        let placements = joints
            .iter()
            .enumerate()
            .map(|(k, &j)| if k == 0 { from_base.mul(&self.placements[j]) } else { self.placements[j] })
            .collect();
        let mut frames =
            vec![Frame { name: base.to_string(), parent_joint: None, offset: crate::spatial::SE3::identity() }];
        for (i, f) in self.frames.iter().enumerate() {
            if i == b.0 {
                continue;
            }
            match f.parent_joint {
                Some(j) if index[j].is_some() => {
                    frames.push(Frame { parent_joint: index[j], ..f.clone() });
                }
                p if p == base_frame.parent_joint => {
                    frames.push(Frame { parent_joint: None, offset: from_base.mul(&f.offset), ..f.clone() });
                }
                _ => {}
            }
        }
        let tip_id = frames.iter().position(|f| f.name == tip).unwrap_or(0);
        let bodies = self
            .bodies
            .iter()
            .filter_map(|b| {
                let name = &self.frames[b.frame.0].name;
                let at = frames.iter().position(|f| &f.name == name)?;
                // a body on the base frame `base` keeps its place in it
                Some(super::Body { frame: FrameId(at), ..*b })
            })
            .collect();
        let mut kept: Vec<Joint> = joints.iter().map(|&j| self.joints[j].clone()).collect();
        for joint in kept.iter_mut() {
            let Some(m) = joint.mimic.as_mut() else { continue };
            match index[m.master] {
                Some(k) => m.master = k,
                None => {
                    return Err(Error::invalid(
                        "tip",
                        format!(
                            "the chain from '{base}' to '{tip}' passes mimic joint '{}', whose master '{}' is off it; \
                             load the model with mimic joints as joints of their own (mimic=False) to cut this chain",
                            joint.name, self.joints[m.master].name
                        ),
                    ))
                }
            }
        }
        Ok(Model {
            name: self.name.clone(),
            layout: Layout::new(&kept)?,
            joints: kept,
            placements,
            topology: Topology::chain(joints.len()),
            frames,
            tip: FrameId(tip_id),
            implicit_tip: false,
            bodies,
        })
    }

    /// The frames' names on the way from the base to `frame`, for messages.
    fn path_names(&self, frame: FrameId) -> String {
        let support = self.frame_support(frame);
        let mut names = vec![self.frames[0].name.clone()];
        names.extend(
            support
                .iter()
                .filter_map(|&j| self.frames.iter().find(|f| f.parent_joint == Some(j)).map(|f| f.name.clone())),
        );
        names.join(" -> ")
    }
}

impl Model {
    /// This model with the joints `locked` (by name) fixed at their values
    /// in `q` (`nq`), as Pinocchio's `buildReducedModel`: each locked
    /// joint's motion at `q` folds into the placements of the joints and
    /// frames below it, so every frame keeps its name and, at the other
    /// joints' values, its pose. A mimic joint is locked with its master;
    /// locking a mimic joint alone is an error.
    pub fn reduced(&self, locked: &[&str], q: &[f64]) -> Result<Model> {
        self.check_configuration(q)?;
        let n = self.joints.len();
        let mut lock = vec![false; n];
        for name in locked {
            let j = self.joint_id(name)?;
            if let Some(m) = self.joints[j].mimic {
                if !locked.contains(&self.joints[m.master].name.as_str()) {
                    return Err(Error::invalid(
                        "lock",
                        format!(
                            "'{name}' mimics '{}', which is not locked; lock its master instead",
                            self.joints[m.master].name
                        ),
                    ));
                }
            }
            lock[j] = true;
        }
        for j in 0..n {
            if let Some(m) = self.joints[j].mimic {
                lock[j] |= lock[m.master];
            }
        }
        // carry[j]: from the nearest kept ancestor's moving frame (or the base)
        // to locked joint j's moving frame at q.
        let mut carry = vec![crate::spatial::SE3::identity(); n];
        let mut index = vec![None; n];
        let (mut joints, mut placements, mut parents) = (Vec::new(), Vec::new(), Vec::new());
        // the nearest kept ancestor of joint j (j itself when kept), remapped
        let mut kept_above: Vec<Option<usize>> = vec![None; n];
        let identity = crate::spatial::SE3::identity();
        for j in 0..n {
            let parent = self.topology.parent(j);
            let from = match parent {
                Some(p) if lock[p] => carry[p],
                _ => identity,
            };
            let pre = from.mul(&self.placements[j]);
            let above = parent.and_then(|p| kept_above[p]);
            if lock[j] {
                carry[j] = pre.mul(&self.joint_motion(q, j));
                kept_above[j] = above;
            } else {
                index[j] = Some(joints.len());
                kept_above[j] = index[j];
                joints.push(self.joints[j].clone());
                placements.push(pre);
                parents.push(above);
            }
        }
        for joint in joints.iter_mut() {
            if let Some(m) = joint.mimic.as_mut() {
                m.master = index[m.master].unwrap_or(m.master);
            }
        }
        let frames = self
            .frames
            .iter()
            .map(|f| match f.parent_joint {
                Some(j) if lock[j] => {
                    Frame { parent_joint: kept_above[j], offset: carry[j].mul(&f.offset), ..f.clone() }
                }
                Some(j) => Frame { parent_joint: index[j], ..f.clone() },
                None => f.clone(),
            })
            .collect();
        Ok(Model {
            name: self.name.clone(),
            layout: Layout::new(&joints)?,
            joints,
            placements,
            topology: Topology::new(parents)?,
            frames,
            tip: self.tip,
            implicit_tip: self.implicit_tip,
            bodies: self.bodies.clone(),
        })
    }
}
