//! The plant's structured solves against a general LU, and the Karnopp stop's energy.

use cmdshape::limits::Valid;
use cmdshape::robot::{Friction, Plant, PlantModel, RobotParams, State, StickSlip, smooth_sign};
use nalgebra::Vector4;

/// The structured stuck solve equals a general LU solve of M with each stuck column
/// replaced by a unit column (its unknown is the holding force), for all 16 stuck sets.
#[test]
fn stuck_solve_matches_lu() {
    let plant = Plant::new(Valid::new(&RobotParams::default()).unwrap());
    let theta2: f64 = 1.1;
    let m = plant.mass_matrix(theta2);
    let (m11, m12) = (m[(0, 0)], m[(0, 1)]);
    let f = [0.3, -0.2, 0.05, 0.11];
    for set in 0..16u32 {
        let stuck = [0, 1, 2, 3].map(|i| set & (1 << i) != 0);
        let (a, hold) = plant.solve_stuck(f, m11, m12, stuck);
        let mut general = m;
        for (i, &st) in stuck.iter().enumerate() {
            if st {
                general.set_column(i, &Vector4::ith(i, 1.0));
            }
        }
        let z = general.lu().solve(&Vector4::from(f)).unwrap();
        for i in 0..4 {
            let (got, other) = if stuck[i] {
                (hold[i], a[i])
            } else {
                (a[i], hold[i])
            };
            assert!(
                (got - z[i]).abs() < 1e-12 * (1.0 + z[i].abs()),
                "set {set:04b}, {i}"
            );
            assert_eq!(other, 0.0);
        }
    }
}

/// Every Karnopp stop removes kinetic energy (never adds it), leaves the stuck velocities
/// exactly 0 and the slipping rows' momentum (M θ̇)_j unchanged, on a default robot whose
/// motors are driven back and forth (each reversal a stop of a motor, and through m14 and
/// the springs stops of the links). Zeroing the stopped velocity alone, as before, would
/// have added energy at some of these same events.
#[test]
fn a_stop_never_adds_energy() {
    let plant = Plant::new(Valid::new(&RobotParams::default()).unwrap());
    let h = 2.5e-4;
    let mut x: State = [0.0; 8];
    let mut s = StickSlip::new(&x);
    let (mut events, mut naive_gains, mut largest_gain) = (0, 0, 0.0_f64);
    for k in 0..(6.0 / h) as usize {
        let t = k as f64 * h;
        let torque = [
            0.05 * (2.0 * std::f64::consts::PI * 0.9 * t).sin(),
            0.04 * (2.0 * std::f64::consts::PI * 1.4 * t + 1.0).sin(),
        ];
        plant.break_away(&x, &mut s, torque);
        plant.integrate(&mut x, &s, torque, h);
        let (before, stuck_before) = (x, s.stuck());
        let removed = plant.stop(&mut x, &mut s);
        if s.stuck() == stuck_before {
            assert_eq!(x, before);
            assert_eq!(removed, 0.0);
            continue;
        }
        events += 1;
        let energy = plant.kinetic_energy(&before);
        assert!(
            removed >= -1e-15 * energy,
            "step {k}: a stop added {} J of {energy} J",
            -removed
        );
        let (m, w0, w1) = (
            plant.mass_matrix(x[1]),
            Vector4::new(before[4], before[5], before[6], before[7]),
            Vector4::new(x[4], x[5], x[6], x[7]),
        );
        let (p0, p1) = (m * w0, m * w1);
        for i in 0..4 {
            if s.stuck()[i] {
                assert_eq!(x[4 + i], 0.0, "step {k}: stuck {i} still moves");
            } else {
                assert!(
                    (p0[i] - p1[i]).abs() <= 1e-12 * p0.norm(),
                    "step {k}: row {i} momentum {} -> {}",
                    p0[i],
                    p1[i]
                );
            }
        }
        let mut naive = before;
        for i in 0..4 {
            if s.stuck()[i] {
                naive[4 + i] = 0.0;
            }
        }
        let gain = plant.kinetic_energy(&naive) - energy;
        if gain > 0.0 {
            naive_gains += 1;
            largest_gain = largest_gain.max(gain / energy);
        }
    }
    println!(
        "{events} stops; zeroing alone would have added energy at {naive_gains} \
         (at most {largest_gain:.2e} of the kinetic energy)"
    );
    assert!(events >= 20, "only {events} stops: no test");
    assert!(
        naive_gains > 0,
        "no stop where zeroing alone adds energy: no test"
    );
}

/// The structured solve equals a general LU solve of the full 4×4 system.
#[test]
fn structured_solve_matches_lu() {
    for model in [PlantModel::Full, PlantModel::Reduced] {
        let robot = RobotParams {
            model,
            friction: Friction::Smoothed,
            ..RobotParams::default()
        };
        let plant = Plant::new(Valid::new(&robot).unwrap());
        let x: State = [0.3, 1.1, 1.7, 5.2, 0.8, -1.3, 4.0, -6.0];
        let torque = [0.7, -0.4];
        let a = plant.acceleration(&x, &StickSlip::new(&x), torque);
        let (s, _) = x[1].sin_cos();
        let q = Vector4::new(x[0], x[1], x[2], x[3]);
        let w = Vector4::new(x[4], x[5], x[6], x[7]);
        let v = Vector4::new(
            -robot.p3 * (2.0 * x[4] * x[5] + x[5] * x[5]) * s,
            robot.p3 * x[4] * x[4] * s,
            0.0,
            0.0,
        );
        // The Coulomb levels and velocity scale the plant takes from its parameters.
        let coulomb = [robot.d1, robot.d2, robot.d3, robot.d4];
        let d =
            Vector4::from_fn(|i, _| coulomb[i] * smooth_sign(w[i], robot.coulomb_velocity_scale));
        let t = Vector4::new(0.0, 0.0, torque[0], torque[1]);
        let rhs = t - v - plant.damping_matrix() * w - plant.stiffness_matrix() * q - d;
        let expected = plant.mass_matrix(x[1]).lu().solve(&rhs).unwrap();
        for i in 0..4 {
            assert!((a[i] - expected[i]).abs() < 1e-10 * (1.0 + expected[i].abs()));
        }
    }
}

/// θ̈ is a function of the state alone: a plant that evaluated other configurations before
/// (its last θ2's sine and cosine are kept for the next evaluation) gives, bit for bit, what a
/// new plant gives, whichever θ2 it saw last — the same one, a nearby one, or none — and M
/// follows the same θ2.
#[test]
fn acceleration_depends_on_the_state_only() {
    let robot = RobotParams::default();
    let used = Plant::new(Valid::new(&robot).unwrap());
    let states: [State; 4] = [
        [0.1, 0.7, 0.5, 3.5, 0.2, -0.4, 1.0, -2.0],
        [0.1, 0.7 + 1e-12, 0.5, 3.5, 0.2, -0.4, 1.0, -2.0],
        [0.3, -1.2, 1.5, -6.0, 0.0, 0.3, 0.0, 1.5],
        [0.1, 0.7, 0.5, 3.5, 0.2, -0.4, 1.0, -2.0],
    ];
    for (k, x) in states.iter().chain(states.iter().rev()).enumerate() {
        let s = StickSlip::new(x);
        let torque = [0.4, -0.25];
        let fresh = Plant::new(Valid::new(&robot).unwrap());
        let (got, want) = (
            used.acceleration(x, &s, torque),
            fresh.acceleration(x, &s, torque),
        );
        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "state {k}");
        assert_eq!(used.kinetic_energy(x), fresh.kinetic_energy(x), "state {k}");
    }
}

/// Issue 19.3: a plant is built only from checked parameters ([`Valid`]): a robot whose
/// inertia matrix is not positive definite at every θ2 (p3² ≥ p1 p2) never becomes one.
#[test]
fn a_plant_takes_only_checked_parameters() {
    let robot = RobotParams::default();
    assert!(Valid::new(&robot).is_ok());
    let singular = RobotParams {
        p3: (robot.p1 * robot.p2).sqrt(),
        ..robot
    };
    let e = Valid::new(&singular).unwrap_err().to_string();
    assert!(e.contains("p3") && e.contains("positive definite"), "{e}");
}
