//! A compact, exact byte form of a [`Model`]: what another process needs to
//! rebuild the same chain (its name, joints, placements, frames and tip),
//! every number stored as its IEEE bits, so forward kinematics of the copy
//! equals the original's bit for bit.
//!
//! Layout (little-endian): the magic `DIFFIKM2`; the name; the joint count
//! and per joint its name, child link, parent joint (`u32::MAX` for the
//! base), kind (0 revolute, 1 continuous, 2 prismatic, 3 helical), pitch,
//! axis (3), lower, upper, velocity, effort limits, mimic master
//! (`u32::MAX` for none), multiplier and offset, and placement (kinds 4
//! free-flyer, 5 planar, 6 spherical); the frame count and per frame its name, parent
//! joint (`u32::MAX` for none) and offset; the tip index and a byte: 1 when
//! no one named the tip of a branching tree; the body count and per body its
//! frame, mass and centre of mass (3). Strings are a
//! `u32` byte length and UTF-8; a pose is 9 rotation values (column-major)
//! and 3 translation values. Reading checks everything a builder would
//! (counts against the bytes left, unit axes, ordered limits, rigid poses,
//! unique names, parents in range), so bytes from a file or a network are
//! safe to load. Bytes of the first form, `DIFFIKM1` (a chain: no parent
//! field), still load.

use nalgebra::{Matrix3, Vector3};

use super::builder::check_limits;
use super::{Frame, FrameId, Joint, JointKind, Layout, Model, Topology};
use crate::error::{Error, Result};
use crate::spatial::{is_rotation, SE3};

const MAGIC: &[u8; 8] = b"DIFFIKM2";
/// The form before trees: joint `i` hangs from joint `i - 1`.
const MAGIC_CHAIN: &[u8; 8] = b"DIFFIKM1";
/// How far a stored rotation may be from orthonormal (it was exact when written).
const ROTATION_TOLERANCE: f64 = 1e-9;
/// How far a stored axis may be from unit length.
const AXIS_TOLERANCE: f64 = 1e-9;

impl Model {
    /// The model as bytes; [`Model::from_bytes`] rebuilds it exactly.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::with_capacity(256 + 200 * self.joints.len()));
        w.0.extend_from_slice(MAGIC);
        w.string(&self.name);
        w.count(self.joints.len());
        for (i, (joint, placement)) in self.joints.iter().zip(&self.placements).enumerate() {
            w.string(&joint.name);
            w.string(&joint.child_link);
            w.count(self.topology.parent(i).unwrap_or(u32::MAX as usize));
            let (kind, pitch) = match joint.kind {
                JointKind::Revolute => (0u8, 0.0),
                JointKind::Continuous => (1, 0.0),
                JointKind::Prismatic => (2, 0.0),
                JointKind::Helical { pitch } => (3, pitch),
                JointKind::FreeFlyer => (4, 0.0),
                JointKind::Planar => (5, 0.0),
                JointKind::Spherical => (6, 0.0),
            };
            w.0.push(kind);
            w.f64s(&[pitch, joint.axis.x, joint.axis.y, joint.axis.z]);
            w.f64s(&[joint.lower, joint.upper, joint.velocity, joint.effort]);
            let (master, multiplier, offset) =
                joint.mimic.map_or((u32::MAX as usize, 1.0, 0.0), |m| (m.master, m.multiplier, m.offset));
            w.count(master);
            w.f64s(&[multiplier, offset]);
            w.pose(placement);
        }
        w.count(self.frames.len());
        for frame in &self.frames {
            w.string(&frame.name);
            w.count(frame.parent_joint.unwrap_or(u32::MAX as usize));
            w.pose(&frame.offset);
        }
        w.count(self.tip.0);
        w.0.push(u8::from(self.implicit_tip));
        w.count(self.bodies.len());
        for b in &self.bodies {
            w.count(b.frame.0);
            w.f64s(&[b.mass, b.com.x, b.com.y, b.com.z]);
        }
        w.0
    }

    /// Rebuilds a model from [`Model::to_bytes`]. Bytes that are cut short,
    /// from another format, or describe an invalid chain give
    /// [`Error::InvalidParameter`] naming what is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<Model> {
        let mut r = Reader { bytes, at: 0 };
        let tree = match r.take(MAGIC.len())? {
            m if m == MAGIC => true,
            m if m == MAGIC_CHAIN => false,
            _ => return Err(bad("they do not start with DIFFIKM2; pass what Model.to_bytes returned")),
        };
        let name = r.string()?;
        let n = r.count(1 + 8 * 8)?;
        let mut joints = Vec::with_capacity(n);
        let mut placements = Vec::with_capacity(n);
        let mut parents = Vec::with_capacity(n);
        for i in 0..n {
            let (joint, parent, placement) = r.joint(tree, i)?;
            joints.push(joint);
            parents.push(parent);
            placements.push(placement);
        }
        let topology = Topology::new(parents).map_err(|e| bad(e.to_string()))?;
        let nf = r.count(4 + 12 * 8)?;
        let mut frames: Vec<Frame> = Vec::with_capacity(nf);
        for i in 0..nf {
            let name = r.string()?;
            let parent = r.u32()?;
            let parent_joint = if parent == u32::MAX { None } else { Some(parent as usize) };
            if parent_joint.is_some_and(|p| p >= n) || (i == 0 && parent_joint.is_some()) {
                return Err(bad(format!(
                    "frame '{name}' hangs from joint {parent}; frame 0 is the base and the others need the base or one of the {n} joints"
                )));
            }
            if frames.iter().any(|f| f.name == name) {
                return Err(bad(format!("the frame name '{name}' is used twice")));
            }
            let offset = r.pose(&format!("offset of frame '{name}'"))?;
            frames.push(Frame { name, parent_joint, offset });
        }
        let tip = r.u32()? as usize;
        let implicit_tip = tree && r.take(1)?[0] != 0;
        let mut bodies = Vec::new();
        if tree {
            let nb = r.count(4 + 4 * 8)?;
            for _ in 0..nb {
                let frame = r.u32()? as usize;
                let (mass, x, y, z) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
                if frame >= frames.len()
                    || !(mass.is_finite() && mass > 0.0)
                    || ![x, y, z].iter().all(|v| v.is_finite())
                {
                    return Err(bad(format!("a body has frame {frame}, mass {mass} or a non-finite centre of mass")));
                }
                bodies.push(super::Body { frame: FrameId(frame), mass, com: Vector3::new(x, y, z) });
            }
        }
        if tip >= frames.len() {
            return Err(bad(format!("the tip is frame {tip} of {}", frames.len())));
        }
        if r.at != bytes.len() {
            return Err(bad(format!("{} bytes follow the model", bytes.len() - r.at)));
        }
        let layout = Layout::new(&joints).map_err(|e| bad(e.to_string()))?;
        Ok(Model { name, layout, joints, placements, topology, frames, tip: FrameId(tip), implicit_tip, bodies })
    }
}

fn bad(reason: impl Into<String>) -> Error {
    Error::invalid("model bytes", reason)
}

struct Writer(Vec<u8>);

impl Writer {
    fn count(&mut self, n: usize) {
        self.0.extend_from_slice(&(n as u32).to_le_bytes());
    }

    fn string(&mut self, s: &str) {
        self.count(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }

    fn f64s(&mut self, values: &[f64]) {
        for v in values {
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    fn pose(&mut self, pose: &SE3) {
        let r: Vec<f64> = pose.rotation.iter().copied().collect();
        self.f64s(&r);
        self.f64s(pose.translation.as_slice());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, len: usize) -> Result<&'a [u8]> {
        let end = self.at.checked_add(len).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(bad(format!("they end after {} bytes, in the middle of the model", self.bytes.len())));
        };
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }

    fn u32(&mut self) -> Result<u32> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A count of items of at least `item_bytes` each: never more than the bytes left can hold.
    fn count(&mut self, item_bytes: usize) -> Result<usize> {
        let n = self.u32()? as usize;
        if n.saturating_mul(item_bytes) > self.bytes.len() - self.at {
            return Err(bad(format!(
                "they announce {n} items but hold only {} more bytes",
                self.bytes.len() - self.at
            )));
        }
        Ok(n)
    }

    fn f64(&mut self) -> Result<f64> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }

    fn string(&mut self) -> Result<String> {
        let n = self.count(1)?;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| bad("a name is not UTF-8"))
    }

    fn pose(&mut self, what: &str) -> Result<SE3> {
        let mut v = [0.0; 12];
        for x in v.iter_mut() {
            *x = self.f64()?;
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("the {what} is not finite")));
        }
        let rotation = Matrix3::from_column_slice(&v[..9]);
        if !is_rotation(&rotation, ROTATION_TOLERANCE) {
            return Err(bad(format!("the {what} is not a rigid transform")));
        }
        Ok(SE3::new(rotation, Vector3::new(v[9], v[10], v[11])))
    }

    /// One joint, the `i`-th; `tree`: the bytes carry its parent.
    fn joint(&mut self, tree: bool, i: usize) -> Result<(Joint, Option<usize>, SE3)> {
        let name = self.string()?;
        let child_link = self.string()?;
        let parent = if tree { self.u32()? } else { i.checked_sub(1).map_or(u32::MAX, |p| p as u32) };
        let parent = if parent == u32::MAX { None } else { Some(parent as usize) };
        if parent.is_some_and(|p| p >= i) {
            return Err(bad(format!("joint '{name}' hangs from a joint after it; joints come after their parent")));
        }
        let kind = self.take(1)?[0];
        let pitch = self.f64()?;
        let kind = match kind {
            0 => JointKind::Revolute,
            1 => JointKind::Continuous,
            2 => JointKind::Prismatic,
            3 if pitch.is_finite() => JointKind::Helical { pitch },
            4 if tree => JointKind::FreeFlyer,
            5 if tree => JointKind::Planar,
            6 if tree => JointKind::Spherical,
            _ => return Err(bad(format!("joint '{name}' has an unknown kind or a non-finite pitch"))),
        };
        let axis = Vector3::new(self.f64()?, self.f64()?, self.f64()?);
        if !axis.iter().all(|a| a.is_finite()) || (axis.norm() - 1.0).abs() > AXIS_TOLERANCE {
            return Err(bad(format!("joint '{name}' has an axis that is not a unit vector")));
        }
        let (lower, upper, velocity, effort) = (self.f64()?, self.f64()?, self.f64()?, self.f64()?);
        if kind.is_one_value() {
            check_limits(&name, kind, &super::Limits { lower, upper, velocity, effort })?;
        } else if lower.is_nan() || upper.is_nan() || lower > upper || velocity.is_nan() || velocity <= 0.0 {
            return Err(bad(format!(
                "joint '{name}' has unordered translation limits or a non-positive velocity limit"
            )));
        }
        let mimic = if tree {
            let master = self.u32()?;
            let (multiplier, offset) = (self.f64()?, self.f64()?);
            (master != u32::MAX).then_some(super::Mimic { master: master as usize, multiplier, offset })
        } else {
            None
        };
        let placement = self.pose(&format!("placement of joint '{name}'"))?;
        Ok((Joint { name, child_link, kind, axis, mimic, lower, upper, velocity, effort }, parent, placement))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::expect_used)]
    use super::*;
    use crate::model::robots;

    fn builtins() -> Vec<Model> {
        robots::NAMES.iter().filter_map(|n| robots::by_name(n).ok()).collect()
    }

    #[test]
    fn round_trip_is_exact() {
        let models = builtins();
        assert!(models.len() >= 5);
        for m in models {
            let copy = Model::from_bytes(&m.to_bytes()).expect("round trip");
            assert_eq!(copy.to_bytes(), m.to_bytes());
            assert_eq!(copy.frame_names(), m.frame_names());
            assert_eq!(copy.tip(), m.tip());
            let q = m.random_configurations(20, 7).expect("draws");
            let (mut da, mut db) = (m.data(), copy.data());
            for row in q.chunks(m.nq()) {
                for f in 0..m.frames().len() {
                    let a = m.fk_frame(&mut da, row, FrameId(f)).expect("fk");
                    let b = copy.fk_frame(&mut db, row, FrameId(f)).expect("fk");
                    assert_eq!(a.rotation, b.rotation);
                    assert_eq!(a.translation, b.translation);
                }
            }
        }
    }

    #[test]
    fn every_truncation_and_bad_byte_is_an_error() {
        let m = robots::by_name("panda").expect("panda");
        let bytes = m.to_bytes();
        for len in 0..bytes.len() {
            assert!(Model::from_bytes(&bytes[..len]).is_err(), "cut at {len}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(Model::from_bytes(&longer).is_err());
        // flipping any one byte never panics; most give an error
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0xA5;
            if let Ok(copy) = Model::from_bytes(&b) {
                assert_eq!(copy.nq(), m.nq());
            }
        }
    }

    #[test]
    fn wrong_magic_says_what_to_pass() {
        let err = Model::from_bytes(b"not a model").expect_err("refused");
        assert!(err.to_string().contains("Model.to_bytes"), "{err}");
    }
}
