//! The count of numbers in a result's JSON (the jobs' memory account).

use cmdshape::server::jobs::registry::numbers_in;

#[test]
fn numbers_are_counted_outside_strings_once_each() {
    assert_eq!(numbers_in(r#"{"t":[0,1.5e-3,-2,1E+9],"n":7}"#), 5);
    assert_eq!(numbers_in(r#"{"name":"l1 rho 0.5, \"2\" x-3","v":[]}"#), 0);
    assert_eq!(numbers_in(r#"[true,null,-0.0,"\\",12]"#), 2);
}
