//! The library's non-generic JSON entry points (`cmdshape::json`): they read and write
//! exactly what serde_json does with the same types, name the field at fault, refuse
//! trailing text, and refuse a non-finite number as `table::to_json` does.

use cmdshape::json::{FromJson, ToJson, design_answer_pretty};
use cmdshape::robot::{self, LinkModes};
use cmdshape::shaping::DesignRequest;
use cmdshape::table::{self, TableError};
use serde_json::Value;

const REQUEST: &str =
    r#"{"basis": "versine", "method": "constrained_l2", "harmonics": 12, "rho": 0.25}"#;

#[test]
fn a_request_reads_as_serde_json_reads_it() {
    let ours = DesignRequest::from_json(REQUEST).unwrap();
    let theirs: DesignRequest = serde_json::from_str(REQUEST).unwrap();
    assert_eq!(
        serde_json::to_value(&ours).unwrap(),
        serde_json::to_value(&theirs).unwrap()
    );
    assert_eq!(ours.harmonics, 12);
    assert_eq!(
        Value::from_json(REQUEST).unwrap(),
        serde_json::from_str::<Value>(REQUEST).unwrap()
    );
}

#[test]
fn a_bad_request_names_its_field_and_trailing_text_is_refused() {
    let e = DesignRequest::from_json(r#"{"basis": "versine", "harmonics": 12.5}"#).unwrap_err();
    assert_eq!(e.path().to_string(), "harmonics");
    assert!(e.inner().to_string().starts_with("invalid type"), "{e}");
    let e = DesignRequest::from_json(r#"{"design": {}}"#).unwrap_err();
    assert!(
        e.inner().to_string().starts_with("unknown field `design`"),
        "{e}"
    );
    // one value and nothing after it
    let e = DesignRequest::from_json(&format!("{REQUEST} {{}}")).unwrap_err();
    assert_eq!(e.path().to_string(), ".");
    assert_eq!(e.inner().classify(), serde_json::error::Category::Syntax);
    assert!(DesignRequest::from_json(&format!("{REQUEST} \n")).is_ok());
}

#[test]
fn a_result_writes_as_the_checked_writer_writes_it() {
    let answer = robot::design_answer(&DesignRequest::from_json(REQUEST).unwrap()).unwrap();
    let compact = answer.to_json().unwrap();
    assert_eq!(compact, table::to_json(&answer).unwrap());
    let pretty = design_answer_pretty(&answer).unwrap();
    assert!(pretty.len() > compact.len() && pretty.contains(&b'\n'));
    assert_eq!(
        serde_json::from_slice::<Value>(&pretty).unwrap(),
        serde_json::from_slice::<Value>(&compact).unwrap()
    );
}

#[test]
fn a_non_finite_result_is_refused_at_its_path() {
    let modes = vec![
        LinkModes {
            theta2: 0.0,
            damped: [1.0, 2.0],
            undamped: [1.0, 2.0],
            damping_ratio: [0.0, 0.0],
        },
        LinkModes {
            theta2: 0.5,
            damped: [1.0, f64::NAN],
            undamped: [1.0, 2.0],
            damping_ratio: [0.0, 0.0],
        },
    ];
    let rows: &[LinkModes] = &modes;
    match rows.to_json() {
        Err(TableError::NonFinite { path }) => assert_eq!(path, "[1].damped[1]"),
        other => panic!("{other:?}"),
    }
    let finite: &[LinkModes] = &modes[..1];
    assert_eq!(
        serde_json::from_slice::<Value>(&finite.to_json().unwrap()).unwrap(),
        serde_json::to_value(finite).unwrap()
    );
}
