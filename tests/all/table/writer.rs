//! The CSV writer: exact numbers, quoting, a reader's round trip, the refusals.

use cmdshape::table::{Column, Table, TableError, to_json};

#[test]
fn writes_numbers_exactly_and_quotes_text() {
    let mut t = Table::new()
        .text("name", vec!["a,b".into(), "say \"hi\"".into()])
        .num("x_s", vec![0.1, 1e-300]);
    t.push("y", Column::OptNum(vec![None, Some(-2.5)]));
    let text = String::from_utf8(t.to_csv().unwrap()).unwrap();
    assert_eq!(
        text,
        "name,x_s,y\n\"a,b\",0.1,\n\"say \"\"hi\"\"\",1e-300,-2.5\n"
    );
    // Every number reads back to the same f64.
    let back: f64 = text
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(back, 1e-300);
}

#[test]
fn reads_back_through_a_csv_reader_cell_for_cell() {
    let names = vec![
        "plain".to_string(),
        "a,b".into(),
        "say \"hi\"".into(),
        "two\nlines".into(),
        "cr\rlf".into(),
        String::new(),
    ];
    let xs = vec![
        0.1,
        -1e-300,
        1.7976931348623157e308,
        5e-324,
        -0.0,
        123456.789,
    ];
    let opt = vec![Some(2.5), None, Some(-3.0), None, Some(1e21), Some(0.0)];
    let mut t = Table::new()
        .text("label", names.clone())
        .num("x_s", xs.clone());
    t.push("y, m", Column::OptNum(opt.clone()));
    let text = t.to_csv().unwrap();
    let mut reader = csv::Reader::from_reader(text.as_slice());
    assert_eq!(reader.headers().unwrap(), vec!["label", "x_s", "y, m"]);
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), names.len());
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row[0], names[r]);
        let x: f64 = row[1].parse().unwrap();
        assert_eq!(x.to_bits(), xs[r].to_bits(), "row {r}");
        let y = (!row[2].is_empty()).then(|| row[2].parse::<f64>().unwrap());
        assert_eq!(y, opt[r], "row {r}");
    }
    // A row of one empty cell is written `""`, so that a reader does not skip it as a
    // blank line.
    let mut one = Table::new();
    one.push("y", Column::OptNum(vec![None, Some(1.0)]));
    assert_eq!(one.to_csv().unwrap(), b"y\n\"\"\n1.0\n");
    let mut reader = csv::Reader::from_reader(&b"y\n\"\"\n1.0\n"[..]);
    assert_eq!(reader.records().count(), 2);
}

#[test]
fn refuses_a_short_column_and_a_nan_naming_where() {
    let ragged = Table::new().num("a", vec![1.0, 2.0]).num("b", vec![1.0]);
    assert!(matches!(
        ragged.to_csv(),
        Err(TableError::Ragged { ref column, rows: 1, expected: 2 }) if column == "b"
    ));
    let mut nan = Table::new().num("a", vec![1.0, 2.0]);
    nan.push("b", Column::OptNum(vec![None, Some(f64::INFINITY)]));
    assert!(matches!(
        nan.to_csv(),
        Err(TableError::NonFinite { ref path }) if path == "b[1]"
    ));
    assert!(matches!(
        to_json(&[1.0, f64::NAN]),
        Err(TableError::NonFinite { ref path }) if path == "[1]"
    ));
    assert_eq!(to_json(&[1.0, 2.5]).unwrap(), b"[1.0,2.5]");
}
