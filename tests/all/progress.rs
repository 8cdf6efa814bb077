//! The progress and cancel type: clones, parts, observers.

use std::sync::Arc;

use cmdshape::progress::Progress;

#[test]
fn clones_share_the_counts_and_the_flag_parts_only_the_flag() {
    let p = Progress::new();
    assert_eq!(p.fraction(), 0.0);
    let watcher = p.clone();
    p.add_total(4);
    p.advance(1);
    assert_eq!((watcher.done(), watcher.total()), (1, 4));
    assert_eq!(watcher.fraction(), 0.25);
    let part = p.part();
    part.add_total(100);
    part.advance(100);
    assert_eq!(part.fraction(), 1.0);
    assert_eq!((p.done(), p.total()), (1, 4));
    assert!(!part.is_cancelled());
    watcher.cancel();
    assert!(p.is_cancelled() && part.is_cancelled());
    // Past the total (a caller that counted short) still reads as whole, never more.
    p.advance(10);
    assert_eq!(p.fraction(), 1.0);
}

#[test]
fn an_observed_progress_hears_each_change_and_its_parts_are_silent() {
    use std::sync::Mutex;
    let heard = Arc::new(Mutex::new(Vec::new()));
    let log = Arc::clone(&heard);
    let p = Progress::observed(move |f| log.lock().unwrap().push(f));
    p.add_total(4);
    p.advance(1);
    p.advance(3);
    let part = p.part();
    part.add_total(2);
    part.advance(1);
    p.clone().advance(1);
    assert_eq!(*heard.lock().unwrap(), [0.0, 0.25, 1.0, 1.0]);
    // The observer sees the same fraction a reader would.
    assert_eq!(p.fraction(), 1.0);
    assert_eq!(part.fraction(), 0.5);
}
