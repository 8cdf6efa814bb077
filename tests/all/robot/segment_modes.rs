//! The modes of each segment's own configuration (the fixed point).

use cmdshape::progress::Progress;
use cmdshape::robot::{
    ControllerParams, RobotParams, link_modes, move_modes, resolve_segment_modes,
};
use cmdshape::shaping::{self, Basis, DesignRequest, Method, Modes, ModesSource, Solver};

fn versine_l1() -> DesignRequest {
    DesignRequest {
        basis: Basis::Versine,
        method: Method::L1,
        rho: 0.5,
        segments: 2,
        modes: Modes::FromRobot(ModesSource::Robot),
        ..DesignRequest::benchmark(Basis::Versine, Method::L1)
    }
}

/// The resolved configurations are the fixed point: the design of the resolved modes
/// puts link 2 at each segment's θ2 at its mid-time, and each segment's modes are the
/// robot's link modes at that θ2.
#[test]
fn each_segment_takes_the_modes_of_its_own_configuration() {
    let (robot, controller) = (RobotParams::default(), ControllerParams::default());
    let mut req = versine_l1();
    let resolved = resolve_segment_modes(&mut req, &robot, &controller, &Solver, &Progress::new())
        .unwrap()
        .unwrap();
    assert!(resolved.converged, "{resolved:?}");
    assert_eq!(resolved.segments.len(), 2);
    let Modes::PerSegment(lists) = &req.modes else {
        panic!("expected one list per segment, got {:?}", req.modes)
    };
    let trajectory = shaping::motor_trajectory(&req).unwrap();
    let times: Vec<f64> = resolved.segments.iter().map(|s| s.time).collect();
    assert_eq!(times, [0.5, 1.5]);
    let along = move_modes(&robot, &controller, &trajectory, &times).unwrap();
    for (s, seg) in resolved.segments.iter().enumerate() {
        assert!(
            (along[s].modes.theta2 - seg.theta2).abs() <= 1e-5,
            "{seg:?}"
        );
        let exact = link_modes(&robot, &controller, seg.theta2).unwrap();
        assert_eq!(seg.modes, exact.damped);
        assert_eq!(lists[s], exact.damped.to_vec());
    }
    // Link 2 moves 1.2 rad: the first half is near the start, the second near the end.
    assert!(resolved.segments[0].theta2 < 0.6 && resolved.segments[1].theta2 > 0.6);
    assert!(resolved.segments[0].modes[0] != resolved.segments[1].modes[0]);
}

#[test]
fn a_ramped_sinusoid_takes_one_list_at_the_middle_of_the_move() {
    let (robot, controller) = (RobotParams::default(), ControllerParams::default());
    let mut req = DesignRequest {
        modes: Modes::FromRobot(ModesSource::Robot),
        ..DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)
    };
    let resolved = resolve_segment_modes(&mut req, &robot, &controller, &Solver, &Progress::new())
        .unwrap()
        .unwrap();
    assert_eq!(resolved.segments.len(), 1);
    assert_eq!(resolved.segments[0].time, req.move_time / 2.0);
    assert_eq!(
        req.modes,
        Modes::Shared(resolved.segments[0].modes.to_vec())
    );
}

#[test]
fn listed_modes_are_left_as_they_are() {
    let mut req = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    let before = req.clone();
    let out = resolve_segment_modes(
        &mut req,
        &RobotParams::default(),
        &ControllerParams::default(),
        &Solver,
        &Progress::new(),
    )
    .unwrap();
    assert!(out.is_none());
    assert_eq!(req, before);
}

#[test]
fn a_request_the_robot_cannot_read_names_its_field() {
    let (robot, controller) = (RobotParams::default(), ControllerParams::default());
    let mut one_joint = DesignRequest {
        displacement: vec![1.2],
        ..versine_l1()
    };
    let e = resolve_segment_modes(
        &mut one_joint,
        &robot,
        &controller,
        &Solver,
        &Progress::new(),
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("displacement"), "{e}");
    let mut other_ratio = DesignRequest {
        gear_ratio: 4.0,
        ..versine_l1()
    };
    let e = resolve_segment_modes(
        &mut other_ratio,
        &robot,
        &controller,
        &Solver,
        &Progress::new(),
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("gear_ratio"), "{e}");
    assert!(e.to_string().contains("robot.gear_ratio = 5"), "{e}");
    // Unresolved, the shaping core refuses to solve it, by name.
    let e = shaping::motor_trajectory(&versine_l1()).unwrap_err();
    assert_eq!(e.field(), Some("modes"), "{e}");
}
