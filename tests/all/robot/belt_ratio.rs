//! One belt ratio for a request's design(s) and robot (docs/api.md *One belt ratio*): which
//! sides a JSON body states, and what each side takes.

use cmdshape::json::FromJson;
use cmdshape::optimize::OptimizeRequest;
use cmdshape::robot::{RobotParams, StatedRatios, share_belt_ratio};
use cmdshape::robustness::RobustnessRequest;
use cmdshape::shaping::{Basis, DesignRequest, Method};
use serde_json::json;

fn design(ratio: f64) -> DesignRequest {
    DesignRequest {
        gear_ratio: ratio,
        ..DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)
    }
}

#[test]
fn the_stated_sides_are_read_from_the_body() {
    let s = StatedRatios::of(&json!({"design": {"gear_ratio": 4}, "robot": {"p1": 2.0}}));
    assert!(s.design() && !s.robot());
    let s =
        StatedRatios::of(&json!({"designs": [{}, {"gear_ratio": 2}], "robot": {"gear_ratio": 3}}));
    assert!(!s.designs(0) && s.designs(1) && !s.designs(2) && s.robot() && !s.design());
    // null sections, or a body of another shape, state nothing.
    let s = StatedRatios::of(&json!({"design": null, "robot": null}));
    assert!(!s.design() && !s.robot());
    let s = StatedRatios::read(b"[1, 2]");
    assert!(!s.design() && !s.robot() && !s.designs(0));
}

#[test]
fn an_unstated_side_takes_the_stated_one() {
    let default = RobotParams::default().gear_ratio;
    // A robot that states none takes its designs' ratio, and the unstated design takes it.
    let (mut a, mut b, mut robot) = (design(4.0), design(default), RobotParams::default());
    share_belt_ratio([(&mut a, true), (&mut b, false)], &mut robot, false);
    assert_eq!(
        (a.gear_ratio, b.gear_ratio, robot.gear_ratio),
        (4.0, 4.0, 4.0)
    );
    // Designs that state different ratios leave the robot at its default, for the
    // simulation's check to refuse the one that differs; an unstated design takes it.
    let (mut a, mut b, mut c) = (design(4.0), design(3.0), design(default));
    let mut robot = RobotParams::default();
    share_belt_ratio(
        [(&mut a, true), (&mut b, true), (&mut c, false)],
        &mut robot,
        false,
    );
    assert_eq!(
        (a.gear_ratio, b.gear_ratio, c.gear_ratio, robot.gear_ratio),
        (4.0, 3.0, default, default)
    );
    // A stated robot wins over nothing, and never over a stated design.
    let (mut a, mut b) = (design(4.0), design(default));
    let mut robot = RobotParams {
        gear_ratio: 6.0,
        ..RobotParams::default()
    };
    share_belt_ratio([(&mut a, true), (&mut b, false)], &mut robot, true);
    assert_eq!(
        (a.gear_ratio, b.gear_ratio, robot.gear_ratio),
        (4.0, 6.0, 6.0)
    );
    // A ratio out of range stays where it is stated, for its own field's refusal.
    for bad in [0.0, -1.0, 2000.0, f64::NAN] {
        let (mut a, mut robot) = (design(bad), RobotParams::default());
        share_belt_ratio([(&mut a, true)], &mut robot, false);
        assert_eq!(robot.gear_ratio, default);
        let (mut a, mut robot) = (design(default), RobotParams::default());
        robot.gear_ratio = bad;
        share_belt_ratio([(&mut a, false)], &mut robot, true);
        assert_eq!(a.gear_ratio, default);
    }
}

#[test]
fn the_library_readers_share_the_ratio() {
    // An optimisation without a design starts from the benchmark's, at the robot's ratio.
    let r = OptimizeRequest::from_json(r#"{"robot": {"gear_ratio": 4}}"#).unwrap();
    assert_eq!((r.design.gear_ratio, r.robot.gear_ratio), (4.0, 4.0));
    let r = OptimizeRequest::from_json(
        r#"{"design": {"basis": "versine", "method": "l1", "gear_ratio": 3}}"#,
    )
    .unwrap();
    assert_eq!((r.design.gear_ratio, r.robot.gear_ratio), (3.0, 3.0));
    // A robustness study's designs take the nominal robot's; the robot never takes theirs.
    let r = RobustnessRequest::from_json(
        r#"{"designs": [{"basis": "versine", "method": "l1", "gear_ratio": 2}, {"basis": "versine", "method": "zv"}], "robot": {"gear_ratio": 3}, "uncertainty": {"k5": {"distribution": "normal", "spread": 0.1}}}"#,
    )
    .unwrap();
    let ratios: Vec<f64> = r.designs.iter().map(|d| d.gear_ratio).collect();
    assert_eq!((ratios, r.robot.gear_ratio), (vec![2.0, 3.0], 3.0));
}
