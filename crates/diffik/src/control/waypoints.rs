//! A path through via points: straight segments (orientation by slerp)
//! from pose to pose, each timed on its own so that the tool comes to rest
//! at every via point (no corner is cut, no acceleration is unbounded), and
//! the [`Timed`] trait that [`track`](super::track) samples.

use super::trajectory::{Path, Sample, TimeScaling, Trajectory};
use crate::error::{check_finite, Error, Result};
use crate::spatial::SE3;

/// Anything sampled in time for a controller: a [`Trajectory`] or
/// [`Waypoints`].
pub trait Timed: Sync {
    /// Time from start to end, s.
    fn duration(&self) -> f64;
    /// The desired pose, twist and acceleration at `t` (held at the ends).
    fn sample(&self, t: f64) -> Result<Sample>;
}

impl Timed for Trajectory {
    fn duration(&self) -> f64 {
        Trajectory::duration(self)
    }
    fn sample(&self, t: f64) -> Result<Sample> {
        Trajectory::sample(self, t)
    }
}

/// Straight segments through `poses`, the tool at rest at each.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoints {
    segments: Vec<Trajectory>,
    /// Start time of each segment, s.
    starts: Vec<f64>,
    duration: f64,
}

impl Waypoints {
    /// Segments from each pose to the next (at least two poses), each
    /// timed by `timing` (a quintic of that duration per segment, or a
    /// trapezoid with those bounds).
    pub fn new(poses: &[SE3], timing: TimeScaling) -> Result<Self> {
        if poses.len() < 2 {
            return Err(Error::invalid("poses", format!("give at least two poses, got {}", poses.len())));
        }
        let mut segments = Vec::with_capacity(poses.len() - 1);
        let mut starts = Vec::with_capacity(poses.len() - 1);
        let mut t = 0.0;
        for pair in poses.windows(2) {
            let segment = Trajectory::new(Path::Line { start: pair[0], end: pair[1] }, timing)?;
            starts.push(t);
            t += segment.duration();
            segments.push(segment);
        }
        if !t.is_finite() {
            return Err(Error::invalid(
                "poses",
                format!(
                    "the {} segments' durations add up to more than a double holds; use fewer poses or larger bounds",
                    segments.len()
                ),
            ));
        }
        Ok(Self { segments, starts, duration: t })
    }

    /// The segments, in order.
    pub fn segments(&self) -> &[Trajectory] {
        &self.segments
    }
}

impl Timed for Waypoints {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&self, t: f64) -> Result<Sample> {
        check_finite("t", &[t])?;
        // the last segment whose start is at or before t
        let k = self.starts.partition_point(|&s| s <= t).saturating_sub(1);
        let (segment, start) = (&self.segments[k], self.starts[k]);
        let mut sample = segment.sample(t - start)?;
        sample.t = t;
        Ok(sample)
    }
}
