//! NICO's joint motion under setAngle: speeds, stops, later commands,
//! limits, and the samples a recording's joint states are made of.

use affcore_components::joints::{JointTrack, speed_deg_s};
use affcore_components::nico::{JointLimits, NicoError, SetAngle};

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
