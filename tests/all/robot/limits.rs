//! The robot's limits table against the `Default` impls.

use cmdshape::robot::limits::FIELDS;
use cmdshape::robot::{ControllerParams, RobotParams, SimulationParams};

/// Every numeric field of the three sections has one descriptor, and its default is the
/// `Default` impl's (each element's, for a pair).
#[test]
fn the_table_covers_every_numeric_field_with_its_default() {
    let sections = serde_json::json!({
        "robot": RobotParams::default(),
        "controller": ControllerParams::default(),
        "simulation": SimulationParams::default(),
    });
    let mut numeric = Vec::new();
    for (section, fields) in sections.as_object().unwrap() {
        for (name, v) in fields.as_object().unwrap() {
            if v.is_number() || v.is_array() || v.is_null() {
                numeric.push(format!("{section}.{name}"));
            }
        }
    }
    let mut listed: Vec<String> = FIELDS
        .iter()
        .map(|l| l.field.trim_end_matches("[]").to_string())
        .collect();
    numeric.sort();
    listed.sort();
    assert_eq!(numeric, listed);
    for l in FIELDS {
        let (section, name) = l.field.trim_end_matches("[]").split_once('.').unwrap();
        let v = &sections[section][name];
        if let Some(d) = l.default {
            let values = v.as_array().cloned().unwrap_or_else(|| vec![v.clone()]);
            for x in values {
                assert_eq!(x.as_f64(), Some(d), "{}", l.field);
            }
        } else {
            assert!(v.is_array() || v.is_null(), "{}", l.field);
        }
    }
}
