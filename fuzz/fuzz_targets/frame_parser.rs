//! Fuzzes the frame parser and the stream scan on arbitrary bytes: neither may panic or
//! allocate beyond the input; a frame that parses must be consistent, and (unless its
//! positions are scaled or its radii came from diameters, which round) must survive a trip
//! through the writer and the parser bit for bit. Reading only the columns of an eq. 4.1
//! run accepts every frame the full read accepts, with the same values in those columns.
#![no_main]

use espm::dump::{
    ForceRows, Frame, Style, Wanted, parse_frame, parse_frame_wanted, scan::scan, write_frame,
};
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
        check_wanted(&data[at..], line, &frame, used);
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

/// The columns of an eq. 4.1 run (plough type 2) read from `text` agree with the full read
/// `full`, which used `used` bytes.
fn check_wanted(text: &[u8], line: u64, full: &Frame, used: usize) {
    let wanted = Wanted {
        axes: [true, true, false],
        velocities: false,
        forces: ForceRows::OfType(2),
        extras: Some(vec!["pressure".into()]),
    };
    let mut part = Frame::default();
    let part_used = parse_frame_wanted(text, line, &mut part, &wanted)
        .expect("what the full read accepts, the partial read accepts");
    assert_eq!(part_used, used);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!((&part.id, &part.kind), (&full.id, &full.kind));
    assert_eq!(bits(&part.pos[0]), bits(&full.pos[0]));
    assert_eq!(bits(&part.pos[1]), bits(&full.pos[1]));
    assert_eq!(part.radius.as_deref().map(bits), full.radius.as_deref().map(bits));
    assert!(part.vel.is_none());
    if let (Some(p), Some(f)) = (&part.force, &full.force) {
        for k in 0..full.len() {
            if full.kind[k] == 2 {
                assert_eq!(p[0][k].to_bits(), f[0][k].to_bits());
            } else {
                assert!(p[0][k].is_nan());
            }
        }
    }
    assert_eq!(part.force.is_some(), full.force.is_some());
}
