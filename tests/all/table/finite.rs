//! The path of the first non-finite number of a value.

use cmdshape::table::first_non_finite;
use serde::Serialize;

#[derive(Serialize)]
struct Inner {
    values: Vec<f64>,
}

#[derive(Serialize)]
struct Outer {
    name: &'static str,
    inner: Vec<Inner>,
    maybe: Option<f64>,
}

#[test]
fn finds_the_path_of_a_nan() {
    let ok = Outer {
        name: "a",
        inner: vec![Inner { values: vec![1.0] }],
        maybe: None,
    };
    assert_eq!(first_non_finite(&ok), None);
    let bad = Outer {
        name: "a",
        inner: vec![
            Inner { values: vec![1.0] },
            Inner {
                values: vec![1.0, 2.0, f64::NAN],
            },
        ],
        maybe: Some(1.0),
    };
    assert_eq!(
        first_non_finite(&bad).as_deref(),
        Some("inner[1].values[2]")
    );
    assert_eq!(first_non_finite(&f64::INFINITY).as_deref(), Some("."));
}

#[derive(Serialize)]
struct Newtype(Inner);

#[derive(Serialize)]
enum Kind {
    Shared(Vec<f64>),
    Pair { a: f64, b: Option<Newtype> },
}

#[test]
fn the_path_goes_through_options_newtypes_variants_and_maps() {
    let kkt = Some(Newtype(Inner {
        values: vec![0.0, f64::NEG_INFINITY],
    }));
    assert_eq!(first_non_finite(&kkt).as_deref(), Some("values[1]"));
    let shared = vec![Kind::Shared(vec![1.0]), Kind::Shared(vec![2.0, f64::NAN])];
    assert_eq!(first_non_finite(&shared).as_deref(), Some("[1].Shared[1]"));
    let pair = Kind::Pair {
        a: 1.0,
        b: Some(Newtype(Inner {
            values: vec![f32::NAN as f64],
        })),
    };
    assert_eq!(first_non_finite(&pair).as_deref(), Some("b.values[0]"));
    let map = std::collections::BTreeMap::from([("x", 1.0), ("y", f64::INFINITY)]);
    assert_eq!(first_non_finite(&map).as_deref(), Some("y"));
    let by_number = std::collections::BTreeMap::from([(1, f64::NAN)]);
    assert_eq!(first_non_finite(&by_number).as_deref(), Some("<key>"));
    assert_eq!(first_non_finite(&[f32::INFINITY]).as_deref(), Some("[0]"));
    assert_eq!(first_non_finite(&Some(f64::MAX)), None);
}
