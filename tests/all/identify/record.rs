//! Reading a record: Klipper's header, bad cells, duplicate and jittered times.

use cmdshape::identify::{CsvColumns, IdentifyError, RawRecord, RecordFormat, Units};

#[test]
fn klipper_header_stats_line_and_units() {
    let text = "##x_mean=1\n#time,accel_x,accel_y,accel_z\n0.0,1000,0,9810\n\
                0.001,2000,0,9810\n# a comment\n0.002,3000,0,9810\n";
    let r = RawRecord::from_csv(text, &CsvColumns::default()).unwrap();
    assert_eq!(r.format, RecordFormat::Klipper);
    assert_eq!(r.channels.len(), 3);
    assert_eq!(r.channels[0].a, vec![1.0, 2.0, 3.0]);
    assert_eq!(r.lines.as_deref(), Some(&[3, 4, 6][..]));
}

#[test]
fn bad_cells_name_their_line_and_column() {
    let text = "#time,accel_x,accel_y,accel_z\n0,1,2,3\n0.001,1,x,3\n";
    let e = RawRecord::from_csv(text, &CsvColumns::default()).unwrap_err();
    assert_eq!(
        e,
        IdentifyError::Csv {
            line: 3,
            column: "accel_y".into(),
            message: "\"x\" is not a number".into(),
        }
    );
    let text = "a,b\n1,2\n";
    let e = RawRecord::from_csv(text, &CsvColumns::default()).unwrap_err();
    assert!(matches!(e, IdentifyError::Csv { line: 1, ref column, .. } if column == "time"));
}

#[test]
fn duplicate_time_is_named_by_line() {
    let text = "t,a\n0,1\n0.5,2\n0.5,3\n1,4\n";
    let r = RawRecord::from_csv(text, &CsvColumns::default()).unwrap();
    let e = r.uniform(2).unwrap_err();
    assert!(matches!(e, IdentifyError::Csv { line: 4, ref column, .. } if column == "t"));
}

#[test]
fn jittered_times_are_resampled_linearly() {
    // A ramp stays a ramp under linear interpolation, whatever the jitter.
    let t: Vec<f64> = (0..201)
        .map(|k| k as f64 * 0.01 + if k % 3 == 1 { 0.002 } else { 0.0 })
        .collect();
    let a = vec![t.iter().map(|x| 3.0 * x + 1.0).collect()];
    let raw = RawRecord::from_json(t, a, None, Units::MetresPerSecond2).unwrap();
    let (rec, s) = raw.uniform(2).unwrap();
    assert!(s.resampled && s.jitter > 0.1);
    assert!((s.sample_rate - 100.0).abs() < 1e-9);
    for (k, v) in rec.channels[0].a.iter().enumerate() {
        let tk = rec.start + k as f64 / rec.sample_rate;
        assert!((v - (3.0 * tk + 1.0)).abs() < 1e-9);
    }
}
