use super::*;
use std::cell::RefCell;

#[test]
fn timed_against_alternates_and_keeps_each_runs_own_medians() {
    let calls = RefCell::new(Vec::new());
    let mut reference = || {
        calls.borrow_mut().push('r');
        Ok(Some(0.5))
    };
    let mut n = 0.0;
    let ((rg, rw), (g, w)) = timed_against(5, &mut reference, || {
        calls.borrow_mut().push('f');
        n += 1.0;
        Ok(Some(n))
    })
    .unwrap();
    // One warm-up of each, then the reference before each of the five timed runs.
    assert_eq!(
        calls.into_inner().iter().collect::<String>(),
        "rfrfrfrfrfrf"
    );
    assert_eq!(rg, Some(0.5));
    // The timed runs returned 2 … 6 (1 was the warm-up): their median is 4.
    assert_eq!(g, Some(4.0));
    assert!(rw >= 0.0 && w >= 0.0);
    // Without timestamps the GPU medians are absent and the wall ones remain.
    let (r, k) = timed_against(3, &mut || Ok(None), || Ok(None)).unwrap();
    assert_eq!((r.0, k.0), (None, None));
}
