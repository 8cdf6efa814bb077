//! A motor trajectory read from CSV: named columns in any order, quoting, and errors that
//! name the line and the column.

use cmdshape::shaping::MotorTrajectory;

const HEADER: &str = "t,acceleration_1,acceleration_2,velocity_1,velocity_2,position_1,position_2";

#[test]
fn reads_named_columns_in_any_order_with_quoting() {
    let text = "\"position_2\",note,t,acceleration_1,acceleration_2,velocity_1,velocity_2,position_1\n\
                0.5,\"a, quoted \"\"note\"\"\",0,1,2,3,4,5\n\
                \n\
                0.75,plain,0.001,-1,-2,-3,-4,-5e-3\n";
    let t = MotorTrajectory::from_csv(text).unwrap();
    assert_eq!(t.t, [0.0, 0.001]);
    assert_eq!(t.acceleration, [vec![1.0, -1.0], vec![2.0, -2.0]]);
    assert_eq!(t.velocity, [vec![3.0, -3.0], vec![4.0, -4.0]]);
    assert_eq!(t.position, [vec![5.0, -5e-3], vec![0.5, 0.75]]);
}

#[test]
fn errors_name_the_line_and_the_column() {
    let missing = MotorTrajectory::from_csv("t,acceleration_1\n0,1\n").unwrap_err();
    assert!(
        missing.starts_with("1: no column acceleration_2"),
        "{missing}"
    );
    let bad = format!("{HEADER}\n0,0,0,0,0,0,0\n0.001,0,x1,0,0,0,0\n");
    let e = MotorTrajectory::from_csv(&bad).unwrap_err();
    assert_eq!(e, "3: column acceleration_2: \"x1\" is not a number");
    let short = format!("{HEADER}\n0,0,0,0,0,0,0\n0.001,0,0\n");
    let e = MotorTrajectory::from_csv(&short).unwrap_err();
    assert!(
        e.starts_with("3: ") && e.contains('3') && e.contains('7'),
        "{e}"
    );
    let e = MotorTrajectory::from_csv("").unwrap_err();
    assert!(e.starts_with("1: empty file"), "{e}");
}
