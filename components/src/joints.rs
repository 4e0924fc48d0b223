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

#[cfg(test)]
mod tests {
    //! NICO's joint motion under setAngle: speeds, stops, later commands,
    //! limits, and the samples a recording's joint states are made of.

    use crate::joints::{JointTrack, speed_deg_s};
    use crate::nico::{JointLimits, NicoError, SetAngle};

    fn limits() -> JointLimits {
        JointLimits::new([
            ("head_y".to_owned(), -89.0, 79.0),
            ("head_z".to_owned(), -179.0, 180.0),
            ("l_arm_x".to_owned(), 10.0, 75.0),
        ])
        .expect("limits")
    }

    fn set(joint: &str, angle: f64, fraction: f64) -> SetAngle {
        SetAngle {
            param1: joint.to_owned(),
            param2: angle,
            param3: fraction,
        }
    }

    #[test]
    fn joints_start_at_zero_clamped_into_their_limits() {
        let mut track = JointTrack::new(&limits());
        assert_eq!(track.names(), ["head_y", "head_z", "l_arm_x"]);
        track.command(0, &set("head_y", 0.0, 0.1)).expect("a joint");
        let samples = track.advance(0);
        assert_eq!(samples.len(), 1);
        assert_eq!(samples[0].position, vec![0.0, 0.0, 10f64.to_radians()]);
        assert_eq!(samples[0].velocity, vec![0.0; 3]);
    }

    #[test]
    fn a_joint_moves_at_the_commanded_speed_and_stops_on_its_target() {
        let mut track = JointTrack::new(&limits());
        // 0.05 of maximum: 50 degrees a second, so 20 degrees in 0.4 s.
        track
            .command(1_000_000_000, &set("head_y", 20.0, 0.05))
            .expect("a joint");
        assert!(
            track.advance(999_999_999).is_empty(),
            "nothing before the command"
        );
        let samples = track.advance(u64::MAX);
        let times: Vec<u64> = samples.iter().map(|s| s.t_ns).collect();
        assert_eq!(
            times,
            [
                1_000_000_000,
                1_100_000_000,
                1_200_000_000,
                1_300_000_000,
                1_400_000_000
            ]
        );
        let degrees: Vec<f64> = samples.iter().map(|s| s.position[0].to_degrees()).collect();
        for (got, want) in degrees.iter().zip([0.0, 5.0, 10.0, 15.0, 20.0]) {
            assert!((got - want).abs() < 1e-9, "{degrees:?}");
        }
        assert!((samples[1].velocity[0] - 50f64.to_radians()).abs() < 1e-12);
        assert_eq!(samples[4].velocity[0], 0.0, "at rest on the target");
        assert_eq!(samples[4].position[0], 20f64.to_radians());
        assert!(track.finish().is_empty(), "no samples once still");
    }

    #[test]
    fn a_later_command_starts_from_where_the_joint_is() {
        let mut track = JointTrack::new(&limits());
        track
            .command(0, &set("head_z", 20.0, 0.05))
            .expect("a joint");
        // Half way (10 degrees) it is sent back to -20: 30 degrees, 0.6 s.
        track
            .command(200_000_000, &set("head_z", -20.0, 0.05))
            .expect("a joint");
        let samples = track.finish();
        let at = |t: u64| {
            samples
                .iter()
                .find(|s| s.t_ns == t)
                .map(|s| s.position[1].to_degrees())
                .expect("a sample")
        };
        assert!((at(200_000_000) - 10.0).abs() < 1e-9);
        assert!((at(500_000_000) - -5.0).abs() < 1e-9);
        let last = samples.last().expect("samples");
        assert_eq!(last.t_ns, 800_000_000);
        assert_eq!(last.position[1], (-20f64).to_radians());
    }

    #[test]
    fn speed_saturates_and_a_stop_between_grid_points_is_sampled() {
        assert_eq!(speed_deg_s(1.0), speed_deg_s(0.7));
        assert_eq!(speed_deg_s(f64::NAN), 0.0);
        let mut track = JointTrack::new(&limits());
        // 700 degrees a second over 35 degrees: 50 ms.
        track
            .command(0, &set("head_y", 35.0, 1.0))
            .expect("a joint");
        let times: Vec<u64> = track.finish().iter().map(|s| s.t_ns).collect();
        assert_eq!(times, [0, 50_000_000]);
    }

    #[test]
    fn a_speed_of_zero_leaves_the_joint_where_it_is() {
        let mut track = JointTrack::new(&limits());
        track
            .command(0, &set("head_y", 35.0, 0.0))
            .expect("a joint");
        let samples = track.finish();
        assert_eq!(samples.len(), 1);
        assert_eq!(samples[0].position[0], 0.0);
    }

    #[test]
    fn an_unknown_joint_is_an_error_and_a_late_command_waits_for_the_clock() {
        let mut track = JointTrack::new(&limits());
        assert_eq!(
            track.command(0, &set("r_thumb_x", 1.0, 0.1)),
            Err(NicoError::MissingJoint("r_thumb_x".to_owned()))
        );
        track
            .command(500, &set("head_y", 1.0, 0.1))
            .expect("a joint");
        track.advance(1_000);
        track.command(0, &set("head_z", 1.0, 0.1)).expect("a joint");
        let samples = track.finish();
        assert_eq!(samples[0].t_ns, 500, "applied at the last sample's time");
    }
}
