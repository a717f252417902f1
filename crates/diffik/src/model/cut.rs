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
            analysis_cache: Default::default(),
            pose_libraries: Default::default(),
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
