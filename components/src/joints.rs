//! How NICO's joints move under its `setAngle` commands, so that a
//! recording can carry the joint states a 3-D view of the robot moves by.
//!
//! A command sends one joint towards an angle at a fraction of its maximum
//! speed: NICO's motors turn at 1000 x fraction degrees a second, the
//! fraction saturating at 0.7 ([`speed_deg_s`]). A joint moves at that
//! constant speed until it reaches its target; a later command for the
//! same joint starts from wherever the joint is at that moment. Every
//! joint of the configuration starts at 0 degrees (clamped into its
//! limit), and since every target is within the limits, so is every
//! position in between.
//!
//! [`JointTrack`] samples the motion as `sensor_msgs/JointState` does, in
//! radians and radians a second: at each command, every
//! [`JOINT_STATE_PERIOD_NS`] on the clock's grid while a joint moves, and
//! when the last joint stops. It is exact: a position is the start plus
//! speed times elapsed time, never an accumulated sum.

use std::collections::BTreeMap;

use crate::nico::{JointLimits, NicoError, SetAngle};

/// The period of the joint states while a joint moves (10 Hz).
pub const JOINT_STATE_PERIOD_NS: u64 = 100_000_000;

/// Degrees a second at full speed (`fraction_max_speed` = 1).
pub const FULL_SPEED_DEG_S: f64 = 1000.0;

/// The fraction of maximum speed above which NICO's motors turn no faster.
pub const SPEED_SATURATION: f64 = 0.7;

/// The speed of a joint commanded at `fraction` of its maximum, in degrees
/// a second (a non-finite fraction is 0: the joint does not move).
pub fn speed_deg_s(fraction: f64) -> f64 {
    if fraction.is_finite() {
        FULL_SPEED_DEG_S * fraction.clamp(0.0, SPEED_SATURATION)
    } else {
        0.0
    }
}

/// One joint's current motion: from `from` degrees at `t0`, towards
/// `target` at `speed` degrees a second.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Motion {
    from: f64,
    t0: u64,
    target: f64,
    speed: f64,
}

impl Motion {
    fn still(at: f64) -> Motion {
        Motion {
            from: at,
            t0: 0,
            target: at,
            speed: 0.0,
        }
    }

    /// When the joint reaches its target (`None` if it never moves).
    fn end(&self) -> Option<u64> {
        let distance = (self.target - self.from).abs();
        (distance > 0.0 && self.speed > 0.0)
            .then(|| self.t0 + (distance / self.speed * 1e9).ceil() as u64)
    }

    fn moving_at(&self, t: u64) -> bool {
        self.end().is_some_and(|end| t < end)
    }

    fn position(&self, t: u64) -> f64 {
        match self.end() {
            Some(end) if t < end => {
                let travel = self.speed * (t.saturating_sub(self.t0)) as f64 / 1e9;
                self.from + (self.target - self.from).signum() * travel
            }
            Some(_) => self.target,
            None => self.from,
        }
    }

    fn velocity(&self, t: u64) -> f64 {
        if self.moving_at(t) {
            (self.target - self.from).signum() * self.speed
        } else {
            0.0
        }
    }
}

/// The joints' state at one moment, as `sensor_msgs/JointState` carries
/// it: the joints in [`JointTrack::names`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSample {
    /// When (simulated nanoseconds).
    pub t_ns: u64,
    /// Positions in radians.
    pub position: Vec<f64>,
    /// Velocities in radians a second.
    pub velocity: Vec<f64>,
}

/// The motion of every joint of a configuration under the commands given
/// to it, sampled as time advances.
#[derive(Clone, Debug)]
pub struct JointTrack {
    names: Vec<String>,
    motions: Vec<Motion>,
    /// Commands not yet due: (time, order given) -> (joint, target, speed).
    pending: BTreeMap<(u64, u64), (usize, f64, f64)>,
    given: u64,
    /// The last sample's time.
    last: Option<u64>,
}

impl JointTrack {
    /// Every joint of `limits`, still at 0 degrees (clamped into its limit).
    pub fn new(limits: &JointLimits) -> JointTrack {
        let (names, motions) = limits
            .iter()
            .map(|(name, (lo, hi))| (name.to_owned(), Motion::still(0.0_f64.clamp(lo, hi))))
            .unzip();
        JointTrack {
            names,
            motions,
            pending: BTreeMap::new(),
            given: 0,
            last: None,
        }
    }

    /// The joints, in the order of every sample's values.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// A command due at `t_ns`. Commands take effect in time order (those
    /// at the same time in the order given); one due before the last
    /// sample takes effect at the last sample's time.
    pub fn command(&mut self, t_ns: u64, command: &SetAngle) -> Result<(), NicoError> {
        let joint = self
            .names
            .iter()
            .position(|n| *n == command.param1)
            .ok_or_else(|| NicoError::MissingJoint(command.param1.clone()))?;
        let t = self.last.map_or(t_ns, |last| t_ns.max(last));
        self.pending.insert(
            (t, self.given),
            (joint, command.param2, speed_deg_s(command.param3)),
        );
        self.given += 1;
        Ok(())
    }

    /// Whether a joint moves at `t_ns`.
    fn moving_at(&self, t_ns: u64) -> bool {
        self.motions.iter().any(|m| m.moving_at(t_ns))
    }

    /// The next moment to sample after the last sample: the next grid
    /// point or the first joint's stop while moving, whichever is first.
    fn next_motion_sample(&self) -> Option<u64> {
        let last = self.last?;
        if !self.moving_at(last) {
            return None;
        }
        let grid = (last / JOINT_STATE_PERIOD_NS + 1) * JOINT_STATE_PERIOD_NS;
        let stop = self
            .motions
            .iter()
            .filter_map(Motion::end)
            .filter(|&end| end > last)
            .min();
        Some(stop.map_or(grid, |s| s.min(grid)))
    }

    fn sample(&self, t_ns: u64) -> JointSample {
        JointSample {
            t_ns,
            position: self
                .motions
                .iter()
                .map(|m| m.position(t_ns).to_radians())
                .collect(),
            velocity: self
                .motions
                .iter()
                .map(|m| m.velocity(t_ns).to_radians())
                .collect(),
        }
    }

    /// The samples up to and including `until_ns`: the commands due by
    /// then take effect.
    pub fn advance(&mut self, until_ns: u64) -> Vec<JointSample> {
        let mut out = Vec::new();
        loop {
            let command = self.pending.keys().next().map(|&(t, _)| t);
            let next = match (command, self.next_motion_sample()) {
                (Some(c), Some(m)) => c.min(m),
                (c, m) => match c.or(m) {
                    Some(t) => t,
                    None => break,
                },
            };
            if next > until_ns {
                break;
            }
            while let Some(entry) = self.pending.first_entry() {
                if entry.key().0 != next {
                    break;
                }
                let (joint, target, speed) = entry.remove();
                let at = self.motions[joint].position(next);
                self.motions[joint] = Motion {
                    from: at,
                    t0: next,
                    target,
                    speed,
                };
            }
            self.last = Some(next);
            out.push(self.sample(next));
        }
        out
    }

    /// Every remaining sample: the pending commands take effect and the
    /// joints come to rest.
    pub fn finish(&mut self) -> Vec<JointSample> {
        self.advance(u64::MAX)
    }
}
