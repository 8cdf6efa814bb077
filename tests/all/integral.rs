//! Integer fields read from any integral JSON number, and the others refused naming the range.

use cmdshape::integral::{EXACT_FLOAT_MAX, deserialize, option};

#[derive(Debug, serde::Deserialize)]
struct Probe {
    #[serde(deserialize_with = "deserialize")]
    n: u32,
    #[serde(default, deserialize_with = "option")]
    m: Option<u64>,
}

fn read(json: &str) -> Result<Probe, String> {
    serde_json::from_str(json).map_err(|e| e.to_string())
}

#[test]
fn integral_numbers_are_the_integer() {
    for json in ["20", "20.0", "2e1", "2.0E1", "200e-1"] {
        let p = read(&format!("{{\"n\": {json}}}")).unwrap();
        assert_eq!(p.n, 20, "{json}");
        assert_eq!(p.m, None);
    }
    let p = read("{\"n\": 4294967295.0, \"m\": 9007199254740992.0}").unwrap();
    assert_eq!((p.n, p.m), (u32::MAX, Some(EXACT_FLOAT_MAX)));
    let p = read("{\"n\": 0, \"m\": 18446744073709551615}").unwrap();
    assert_eq!(p.m, Some(u64::MAX));
    assert_eq!(read("{\"n\": 1, \"m\": null}").unwrap().m, None);
}

#[test]
fn other_numbers_are_refused_naming_the_range() {
    for (json, kind) in [
        ("20.5", "invalid type"),
        ("-1", "invalid value"),
        ("-1.0", "invalid value"),
        ("4294967296", "invalid value"),
        ("1e30", "invalid value"),
        ("\"20\"", "invalid type"),
    ] {
        let e = read(&format!("{{\"n\": {json}}}")).unwrap_err();
        assert!(e.starts_with(kind), "{json}: {e}");
        assert!(e.contains("0..=4294967295"), "{json}: {e}");
    }
    let e = read("{\"n\": 1, \"m\": 9007199254740994.0}").unwrap_err();
    assert!(e.contains("2^53 = 9007199254740992"), "{e}");
    let e = read("{\"n\": 1, \"m\": 0.5}").unwrap_err();
    assert!(e.starts_with("invalid type"), "{e}");
}
