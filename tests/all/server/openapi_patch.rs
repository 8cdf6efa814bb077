//! The schema patcher: a limit or a patch whose place does not resolve is a miss, and writes nothing.

use cmdshape::limits::FieldLimit;
use cmdshape::server::openapi::{apply_at, finish, place};
use cmdshape::shaping::limits;
use serde_json::{Value, json};

fn schemas() -> Value {
    json!({
        "Request": { "properties": {
            "rate": { "type": "number" },
            "list": { "type": "array", "items": { "type": "number" } },
            "inner": { "$ref": "#/components/schemas/Inner" },
        } },
        "Inner": { "properties": { "gain": { "type": "number" } } },
    })
}

#[test]
fn a_limit_that_names_no_field_is_a_miss_and_writes_nothing() {
    let mut s = schemas();
    let before = s.clone();
    for (field, miss) in [
        ("nope", "the limit of `nope` names no field of Request"),
        (
            "inner.nope",
            "the limit of `inner.nope` names no field of Request",
        ),
        (
            "nope.gain",
            "the limit of `nope.gain` names no field of Request",
        ),
        (
            "rate[]",
            "the limit of `rate[]` names a list that is not one",
        ),
    ] {
        let l = FieldLimit {
            field,
            ..limits::SAMPLE_RATE
        };
        assert_eq!(apply_at(&mut s, "Request", &l), Err(miss.to_string()));
        assert_eq!(s, before, "{field}: a miss changed the schemas");
    }
    // What resolves is written: through a reference, and to a list's elements.
    for field in ["inner.gain", "list[]", "rate"] {
        let l = FieldLimit {
            field,
            ..limits::SAMPLE_RATE
        };
        assert_eq!(apply_at(&mut s, "Request", &l), Ok(()), "{field}");
    }
    let max = json!(limits::SAMPLE_RATE.max);
    assert_eq!(s["Inner"]["properties"]["gain"]["maximum"], max);
    assert_eq!(s["Request"]["properties"]["list"]["items"]["maximum"], max);
    assert_eq!(s["Request"]["properties"]["rate"]["maximum"], max);
}

#[test]
fn a_patch_whose_place_is_missing_is_a_miss_and_creates_nothing() {
    let mut s = schemas();
    assert_eq!(
        place(&mut s, &["Request", "properties", "gone"]).err(),
        Some("the document has no `Request/properties/gone`".to_string())
    );
    assert_eq!(s, schemas());
    // A document without any of the places `finish` patches: each is named, none made.
    let mut doc = json!({ "paths": {}, "components": { "schemas": {} } });
    let misses = finish(&mut doc);
    for expected in [
        "the document has no `paths//api/jobs/{id}/events`",
        "the document has no `paths//api/modes`",
        "the document has no `ScoreRequest`",
        "the document has no `Target`",
        "the document has no `DesignRequest`",
    ] {
        assert!(
            misses.iter().any(|m| m == expected),
            "{expected}: {misses:?}"
        );
    }
    assert_eq!(doc["paths"], json!({}));
    assert_eq!(doc["components"]["schemas"], json!({}));
}
