//! Fuzzes the frame parser and the stream scan on arbitrary bytes: neither may panic or
//! allocate beyond the input; a frame that parses must be consistent, and (unless its
//! positions are scaled or its radii came from diameters, which round) must survive a trip
//! through the writer and the parser bit for bit.
#![no_main]

use espm::dump::{Frame, Style, parse_frame, scan::scan, write_frame};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = scan(data);
    let mut frame = Frame::default();
    let (mut at, mut line) = (0usize, 1u64);
    while at < data.len() {
        let Ok(used) = parse_frame(&data[at..], line, &mut frame) else {
            break;
        };
        assert!(used > 0 && at + used <= data.len());
        check(&frame);
        line += data[at..at + used].iter().filter(|&&b| b == b'\n').count() as u64;
        at += used;
    }
});

fn check(f: &Frame) {
    let n = f.len();
    assert_eq!(f.kind.len(), n);
    assert!(
        f.pos
            .iter()
            .all(|c| c.len() == n && c.iter().all(|v| v.is_finite()))
    );
    assert!(f.extra.iter().all(|(_, c)| c.len() == n));
    let rounds =
        |c: &String| ["xs", "ys", "zs", "xsu", "ysu", "zsu", "diameter"].contains(&c.as_str());
    if f.columns.iter().any(rounds) {
        return;
    }
    let mut text = Vec::new();
    write_frame(&mut text, f, Style::Lammps).expect("a parsed frame can be written");
    let mut again = Frame::default();
    parse_frame(&text, 1, &mut again).expect("a written frame parses");
    assert_eq!(format!("{f:?}"), format!("{again:?}"));
}
