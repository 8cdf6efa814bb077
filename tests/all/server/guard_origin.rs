//! The Host and Origin checks on their own.

use cmdshape::server::Access;
use cmdshape::server::guard::{hostname, origin_allowed};

#[test]
fn hostnames_lose_their_port_only() {
    assert_eq!(hostname("LocalHost:8080"), "localhost");
    assert_eq!(hostname("[::1]:8080"), "[::1]");
    assert_eq!(hostname("[::1]"), "[::1]");
    assert_eq!(hostname("127.0.0.1"), "127.0.0.1");
    assert_eq!(hostname("evil.example:x"), "evil.example:x");
}

#[test]
fn only_the_own_origin_or_an_allowed_one_passes() {
    let none = Access::default();
    let host = Some("127.0.0.1:8080");
    assert!(origin_allowed(&none, "http://127.0.0.1:8080", host));
    assert!(!origin_allowed(&none, "http://127.0.0.1:8081", host));
    assert!(!origin_allowed(&none, "https://evil.example", host));
    assert!(!origin_allowed(&none, "null", host));
    assert!(!origin_allowed(&none, "http://127.0.0.1:8080", None));
    let some = Access {
        allow_origins: vec!["https://app.example".into()],
        ..Access::default()
    };
    assert!(origin_allowed(&some, "https://app.example", host));
    assert!(!origin_allowed(&some, "https://evil.example", host));
}
