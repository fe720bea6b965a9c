//! The pure parsing core: atom rows of a frame into a [`Frame`], from bytes in memory.
//!
//! [`parse_frame`] reads one frame (header and rows) from the start of a byte slice;
//! [`Assembler`] joins several pieces of one timestep (per-processor files) into one frame.
//! Rows are read by a fast reader first: `Tokens` gathers the positions of the fields and
//! newlines of 256 rows at a time, their counts check the rows' form, and only the fields of
//! converted columns are read, 16 bytes at once where the CPU can (`Numbers`). Anything
//! unusual sends the frame's rows to a checking reader, one field at a time, which accepts
//! what it accepts and names the line of what it rejects. Nothing is allocated beyond
//! what the text can hold: a row takes at least two bytes per column, so an absurd
//! `NUMBER OF ATOMS` reserves no more than the bytes that follow allow.

use super::columns::{ForceRows, PosStyle, Role, Wanted, role};
use super::error::{ParseError, ParseErrorKind};
use super::frame::Frame;
use super::header::{Header, describe, parse_header};
#[cfg(target_arch = "x86_64")]
use super::number::Wide;
use super::number::{Bytewise, Numbers, parse_f64, parse_int, parse_uint};
use super::tokens::{Events, Tokens};

/// Where the values of one column go.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slot {
    Id,
    Type,
    /// Index of a real-valued column buffer.
    Float(usize),
    /// A real-valued column converted only on rows of [`Layout::row_type`].
    OfType(usize),
    /// A real-valued column not converted (see [`Wanted`]).
    Skip,
}

/// What the fast reader does with the fields of a row, by their place in it.
#[derive(Debug, Clone, Default, PartialEq)]
struct RowPlan {
    id: usize,
    kind: Option<usize>,
    /// Fields of [`Slot::Float`] columns, with their buffers.
    reals: Vec<(usize, usize)>,
    /// Fields of [`Slot::OfType`] columns, with their buffers.
    of_type: Vec<(usize, usize)>,
    /// The row type whose `of_type` fields are converted.
    row_type: i64,
}

impl RowPlan {
    fn new(slots: &[Slot], row_type: i64) -> RowPlan {
        let mut plan = RowPlan {
            row_type,
            ..RowPlan::default()
        };
        for (i, &slot) in slots.iter().enumerate() {
            match slot {
                Slot::Id => plan.id = i,
                Slot::Type => plan.kind = Some(i),
                Slot::Float(k) => plan.reals.push((i, k)),
                Slot::OfType(k) => plan.of_type.push((i, k)),
                Slot::Skip => {}
            }
        }
        plan
    }
}

/// The type of every atom of a dump without a `type` column.
const UNTYPED: i64 = 1;

/// How the columns of an `ITEM: ATOMS` line fill a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    names: Vec<String>,
    slots: Vec<Slot>,
    /// The slots as the fast reader's plan.
    plan: RowPlan,
    /// Name of each real-valued buffer.
    float_names: Vec<String>,
    has_type: bool,
    pos_style: PosStyle,
    pos: [Option<usize>; 3],
    vel: Option<[Option<usize>; 3]>,
    force: Option<[Option<usize>; 3]>,
    /// Buffer of the radius, and whether it holds diameters.
    radius: Option<(usize, bool)>,
    extra: Vec<usize>,
}

impl Layout {
    /// The layout of `names`, converting the `wanted` columns; an error when id or the
    /// positions are missing.
    pub fn new(names: &[String], wanted: &Wanted) -> Result<Layout, ParseErrorKind> {
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(ParseErrorKind::DuplicateColumn(n.clone()));
            }
        }
        let roles: Vec<Role> = names.iter().map(|n| role(n)).collect();
        let find = |r: Role| roles.iter().position(|&x| x == r);
        let pos_style = PosStyle::ALL
            .into_iter()
            .find(|&s| find(Role::Pos(s, 0)).is_some() && find(Role::Pos(s, 1)).is_some());
        let has_id = find(Role::Id).is_some();
        let Some(pos_style) = pos_style.filter(|_| has_id) else {
            return Err(missing(has_id, pos_style.is_some(), names));
        };
        let mut slots = Vec::with_capacity(names.len());
        let mut float_names = Vec::new();
        let mut float_of = vec![None; names.len()];
        for (i, &r) in roles.iter().enumerate() {
            slots.push(match r {
                Role::Id => Slot::Id,
                Role::Type => Slot::Type,
                _ if !wanted.converts(r, &names[i]) => Slot::Skip,
                _ => {
                    float_of[i] = Some(float_names.len());
                    float_names.push(names[i].clone());
                    match (r, wanted.forces) {
                        (Role::Force(_), ForceRows::OfType(_)) => {
                            Slot::OfType(float_names.len() - 1)
                        }
                        _ => Slot::Float(float_names.len() - 1),
                    }
                }
            });
        }
        let buf = |r: Role| find(r).and_then(|i| float_of[i]);
        // A vector is there when the dump has its x and y components; unwanted ones read 0.
        let triple = |f: fn(usize) -> Role, want: bool| {
            let present = find(f(0)).is_some() && find(f(1)).is_some();
            (want && present).then(|| [0, 1, 2].map(|a| buf(f(a))))
        };
        let radius = buf(Role::Radius)
            .map(|k| (k, false))
            .or_else(|| buf(Role::Diameter).map(|k| (k, true)));
        let mut layout = Layout {
            names: names.to_vec(),
            plan: RowPlan::new(
                &slots,
                match wanted.forces {
                    ForceRows::OfType(t) => t,
                    _ => 0,
                },
            ),
            slots,
            float_names,
            has_type: find(Role::Type).is_some(),
            pos_style,
            pos: [0, 1, 2].map(|a| buf(Role::Pos(pos_style, a))),
            vel: triple(Role::Vel, wanted.velocities),
            force: triple(Role::Force, wanted.forces != ForceRows::None),
            radius,
            extra: Vec::new(),
        };
        layout.extra = (0..layout.float_names.len())
            .filter(|&k| !layout.assigned(k))
            .collect();
        Ok(layout)
    }

    /// Whether buffer `k` fills a named field of the frame.
    fn assigned(&self, k: usize) -> bool {
        let some = Some(k);
        self.pos.contains(&some)
            || self.vel.is_some_and(|v| v.contains(&some))
            || self.force.is_some_and(|f| f.contains(&some))
            || self.radius.is_some_and(|(r, _)| r == k)
    }

    /// Column names, in header order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// The error for a header without id or positions.
fn missing(has_id: bool, has_pos: bool, names: &[String]) -> ParseErrorKind {
    let mut missing = Vec::new();
    if !has_id {
        missing.push("`id`");
    }
    if !has_pos {
        missing.push("positions (`x y`, `xu yu`, `xs ys` or `xsu ysu`)");
    }
    ParseErrorKind::MissingColumns {
        missing: missing.join(" and "),
        present: names.join(" "),
    }
}

/// Column buffers filled row by row.
#[derive(Debug, Default)]
struct Sink {
    id: Vec<u64>,
    kind: Vec<i64>,
    floats: Vec<Vec<f64>>,
}

impl Sink {
    /// Buffers for `layout`'s columns, taken from `pool` (ids and types from `ints`).
    fn new(layout: &Layout, pool: &mut Vec<Vec<f64>>, ints: &mut (Vec<u64>, Vec<i64>)) -> Sink {
        let (mut id, mut kind) = std::mem::take(ints);
        id.clear();
        kind.clear();
        Sink {
            id,
            kind,
            floats: (0..layout.float_names.len())
                .map(|_| pool.pop().unwrap_or_default())
                .collect(),
        }
    }

    fn reserve(&mut self, rows: usize) {
        self.id.reserve(rows);
        self.kind.reserve(rows);
        for f in &mut self.floats {
            f.reserve(rows);
        }
    }

    /// Makes room for `rows` more rows in every buffer (the types' when `typed`).
    fn reserve_rows(&mut self, rows: usize, typed: bool) {
        self.id.reserve(rows);
        if typed {
            self.kind.reserve(rows);
        }
        for f in &mut self.floats {
            f.reserve(rows);
        }
    }

    /// Counts `rows` more rows of every buffer (the types' when `typed`) as filled.
    ///
    /// # Safety
    /// The first `rows` places past the end of each of those buffers have been written
    /// (through `spare_capacity_mut`).
    unsafe fn commit_rows(&mut self, rows: usize, typed: bool) {
        // SAFETY: the caller wrote those places, within the capacity reserved for them.
        unsafe {
            self.id.set_len(self.id.len() + rows);
            if typed {
                self.kind.set_len(self.kind.len() + rows);
            }
            for f in &mut self.floats {
                f.set_len(f.len() + rows);
            }
        }
    }

    /// Drops every value pushed after the first `rows` rows.
    fn truncate(&mut self, rows: usize) {
        self.id.truncate(rows);
        self.kind.truncate(rows);
        for f in &mut self.floats {
            f.truncate(rows);
        }
    }
}

/// Parses one frame from the start of `bytes` into `frame` (refilling its buffers); returns
/// the bytes used (the next frame, if any, starts there). `first_line` numbers the first line.
pub fn parse_frame(bytes: &[u8], first_line: u64, frame: &mut Frame) -> Result<usize, ParseError> {
    parse_frame_wanted(bytes, first_line, frame, &Wanted::default())
}

/// [`parse_frame`], converting only the `wanted` columns.
pub fn parse_frame_wanted(
    bytes: &[u8],
    first_line: u64,
    frame: &mut Frame,
    wanted: &Wanted,
) -> Result<usize, ParseError> {
    let mut asm = Assembler::new(frame, wanted);
    let used = asm.add_piece(bytes, first_line)?;
    let rows_line = first_line + asm.header_lines[0];
    if let Some((first, dup)) = asm.first_duplicate() {
        let id = asm.sink.id[dup];
        return Err(ParseError::new(
            rows_line + dup as u64,
            ParseErrorKind::DuplicateId {
                id,
                first_line: rows_line + first as u64,
            },
        ));
    }
    asm.finish(frame);
    Ok(used)
}

/// Joins the pieces of one timestep (per-processor files, or frames of per-rank files).
#[derive(Debug)]
pub struct Assembler<'w> {
    wanted: &'w Wanted,
    pool: Vec<Vec<f64>>,
    /// The id and type buffers of the frame being refilled.
    ints: (Vec<u64>, Vec<i64>),
    first: Option<(Header, Layout)>,
    sink: Sink,
    /// Header lines of each piece, and the row count before it.
    header_lines: Vec<u64>,
    starts: Vec<usize>,
}

impl<'w> Assembler<'w> {
    /// Starts a frame of the `wanted` columns, taking `frame`'s buffers for reuse.
    pub fn new(frame: &mut Frame, wanted: &'w Wanted) -> Assembler<'w> {
        Assembler {
            wanted,
            ints: (
                std::mem::take(&mut frame.id),
                std::mem::take(&mut frame.kind),
            ),
            pool: recycle(frame),
            first: None,
            sink: Sink::default(),
            header_lines: Vec::new(),
            starts: Vec::new(),
        }
    }

    /// Parses one piece from the start of `bytes`; returns the bytes used.
    pub fn add_piece(&mut self, bytes: &[u8], first_line: u64) -> Result<usize, ParseError> {
        let header = parse_header(bytes, first_line)?;
        let atoms_line = first_line + header.lines - 1;
        match &self.first {
            None => {
                let layout = Layout::new(&header.columns, self.wanted)
                    .map_err(|k| ParseError::new(atoms_line, k))?;
                self.sink = Sink::new(&layout, &mut self.pool, &mut self.ints);
                self.first = Some((header.clone(), layout));
            }
            Some((_, layout)) if layout.names != header.columns => {
                return Err(ParseError::new(
                    atoms_line,
                    ParseErrorKind::PieceColumns {
                        expected: layout.names.join(" "),
                    },
                ));
            }
            Some(_) => {}
        }
        let (_, layout) = self.first.as_ref().expect("set above");
        self.header_lines.push(header.lines);
        self.starts.push(self.sink.id.len());
        let rows_line = first_line + header.lines;
        let body = &bytes[header.len..];
        let start = self.sink.id.len();
        let rows = RowText {
            bytes: body,
            n: header.natoms,
            first_line: rows_line,
        };
        let end = parse_rows(rows, layout, &mut self.sink)?;
        let end = check_end(body, end, header.natoms, rows_line)?;
        if let Some((row, kind)) = bad_radius(layout, &self.sink, start) {
            return Err(ParseError::new(rows_line + (row - start) as u64, kind));
        }
        Ok(header.len + end)
    }

    /// The piece holding row `row` of the assembled frame, and the row's index in it.
    pub fn locate(&self, row: usize) -> (usize, usize) {
        let piece = self.starts.partition_point(|&s| s <= row) - 1;
        (piece, row - self.starts[piece])
    }

    /// Header lines of piece `p`.
    pub fn header_lines(&self, p: usize) -> u64 {
        self.header_lines[p]
    }

    /// Indices (earlier, later) of a repeated atom id, if any.
    pub fn first_duplicate(&self) -> Option<(usize, usize)> {
        first_duplicate(&self.sink.id)
    }

    /// The atom id at assembled row `row`.
    pub fn id(&self, row: usize) -> u64 {
        self.sink.id[row]
    }

    /// Moves the assembled columns into `frame`, converting scaled positions and diameters.
    pub fn finish(mut self, frame: &mut Frame) {
        let Some((header, layout)) = self.first.take() else {
            return;
        };
        let n = self.sink.id.len();
        let mut pool = std::mem::take(&mut self.pool);
        let mut take = |k: Option<usize>, sink: &mut Sink| match k {
            Some(k) => std::mem::take(&mut sink.floats[k]),
            None => {
                let mut v = pool.pop().unwrap_or_default();
                v.clear();
                v.resize(n, 0.0);
                v
            }
        };
        let sink = &mut self.sink;
        frame.pos = layout.pos.map(|k| take(k, sink));
        frame.vel = layout.vel.map(|t| t.map(|k| take(k, sink)));
        frame.force = layout.force.map(|t| t.map(|k| take(k, sink)));
        frame.radius = layout.radius.map(|(k, diameter)| {
            let mut r = take(Some(k), sink);
            if diameter {
                r.iter_mut().for_each(|d| *d *= 0.5);
            }
            r
        });
        frame.extra = layout
            .extra
            .iter()
            .map(|&k| (layout.float_names[k].clone(), take(Some(k), sink)))
            .collect();
        frame.kind = std::mem::take(&mut sink.kind);
        if !layout.has_type {
            frame.kind.clear();
            frame.kind.resize(n, UNTYPED);
        }
        frame.id = std::mem::take(&mut sink.id);
        frame.timestep = header.timestep;
        frame.sim_box = header.sim_box;
        frame.columns = header.columns;
        if layout.pos_style.scaled() {
            unscale(frame);
        }
    }
}

/// The first row from `from` whose radius (or diameter) is not a finite number > 0, and
/// the error for it. One branch-free pass over the column (both readers give one row per
/// line, so the caller finds the line from the row); the row is looked for only on failure.
fn bad_radius(layout: &Layout, sink: &Sink, from: usize) -> Option<(usize, ParseErrorKind)> {
    let (k, _) = layout.radius?;
    let column = &sink.floats[k][from..];
    let good = |v: f64| v > 0.0 && v <= f64::MAX;
    if column.iter().fold(true, |ok, &v| ok & good(v)) {
        return None;
    }
    let row = column.iter().position(|&v| !good(v))?;
    let kind = ParseErrorKind::BadRadius {
        column: layout.float_names[k].clone(),
        value: column[row],
    };
    Some((from + row, kind))
}

/// Empties `frame`'s real-valued buffers, handing them back for reuse.
fn recycle(frame: &mut Frame) -> Vec<Vec<f64>> {
    let mut pool: Vec<Vec<f64>> = std::mem::take(&mut frame.pos).into();
    pool.extend(frame.vel.take().into_iter().flatten());
    pool.extend(frame.force.take().into_iter().flatten());
    pool.extend(frame.radius.take());
    pool.extend(frame.extra.drain(..).map(|(_, v)| v));
    pool.iter_mut().for_each(Vec::clear);
    pool
}

/// Scaled positions to absolute ones, through the (possibly triclinic) box.
fn unscale(frame: &mut Frame) {
    let [x, y, z] = &mut frame.pos;
    for i in 0..x.len() {
        let r = frame.sim_box.unscale([x[i], y[i], z[i]]);
        (x[i], y[i], z[i]) = (r[0], r[1], r[2]);
    }
}

/// Indices (earlier, later) of the first repeated value of `ids`.
pub fn first_duplicate(ids: &[u64]) -> Option<(usize, usize)> {
    let max = ids.iter().copied().max()?;
    let later = if max / 64 <= ids.len() as u64 + 1 {
        let mut seen = vec![0u64; (max / 64 + 1) as usize];
        ids.iter().position(|&id| {
            let (w, b) = ((id / 64) as usize, 1u64 << (id % 64));
            let dup = seen[w] & b != 0;
            seen[w] |= b;
            dup
        })?
    } else {
        let mut order: Vec<u32> = (0..ids.len() as u32).collect();
        order.sort_unstable_by_key(|&i| (ids[i as usize], i));
        order
            .windows(2)
            .filter(|w| ids[w[0] as usize] == ids[w[1] as usize])
            .map(|w| w[1] as usize)
            .min()?
    };
    let earlier = ids.iter().position(|&id| id == ids[later])?;
    Some((earlier, later))
}

/// A piece's rows as text: `n` rows from the start of `bytes`, the first on line `first_line`.
#[derive(Clone, Copy)]
struct RowText<'a> {
    bytes: &'a [u8],
    n: u64,
    first_line: u64,
}

/// Parses `rows`; returns the position after them. The fast reader goes first; on anything
/// unusual its rows are dropped and the checking reader parses them again, to accept what it
/// accepts and name the line of what it rejects.
fn parse_rows(rows: RowText, layout: &Layout, sink: &mut Sink) -> Result<usize, ParseError> {
    let RowText { bytes, n, .. } = rows;
    let fit = bytes.len() / (2 * layout.slots.len());
    sink.reserve(n.min(fit as u64) as usize);
    let before = sink.id.len();
    if let Some(end) = fast_rows(bytes, n, layout, sink) {
        return Ok(end);
    }
    sink.truncate(before);
    checked_rows(rows, layout, sink)
}

/// `n` rows read field by field, every field converted and checked (those of skipped
/// columns too); the position after them, or the error of the first bad row.
fn checked_rows(rows: RowText, layout: &Layout, sink: &mut Sink) -> Result<usize, ParseError> {
    let RowText {
        bytes,
        n,
        first_line,
    } = rows;
    let before = sink.id.len();
    let mut pos = 0;
    for r in 0..n {
        match parse_row(bytes, pos, &layout.slots, sink) {
            Some(next) => pos = next,
            None => return Err(diagnose(bytes, pos, layout, n, r, first_line + r)),
        }
    }
    blank_other_rows(layout, sink, before);
    Ok(pos)
}

/// Sets the [`Slot::OfType`] values of rows (from `from`) of other types to NaN, as the
/// fast reader leaves them.
fn blank_other_rows(layout: &Layout, sink: &mut Sink, from: usize) {
    for slot in &layout.slots {
        let Slot::OfType(k) = *slot else { continue };
        for (i, v) in sink.floats[k].iter_mut().enumerate().skip(from) {
            if sink.kind.get(i).copied().unwrap_or(UNTYPED) != layout.plan.row_type {
                *v = f64::NAN;
            }
        }
    }
}

/// `n` rows of the plain form (fields of number characters separated by spaces or tabs, one
/// row per line, no blank lines), fields found by [`Tokens`] and only those of converted
/// columns read, 16 bytes at once where the CPU can; the position after the rows, or `None`
/// when the rows are not of that form.
fn fast_rows(bytes: &[u8], n: u64, layout: &Layout, sink: &mut Sink) -> Option<usize> {
    #[cfg(target_arch = "x86_64")]
    if Wide::available() {
        // SAFETY: the CPU has the features of `fast_rows_wide`.
        return unsafe { fast_rows_wide(bytes, n, layout, sink) };
    }
    fast_rows_with::<Bytewise>(bytes, n, layout, sink)
}

/// [`fast_rows_with`] [`Wide`], compiled for the CPU features that [`Wide::available`]
/// checks, so that its number reader is inlined and bit counts are single instructions.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3,popcnt,bmi1")]
fn fast_rows_wide(bytes: &[u8], n: u64, layout: &Layout, sink: &mut Sink) -> Option<usize> {
    fast_rows_with::<Wide>(bytes, n, layout, sink)
}

/// [`fast_rows`] with the numbers of `N`.
#[inline(always)]
fn fast_rows_with<N: Numbers>(
    bytes: &[u8],
    n: u64,
    layout: &Layout,
    sink: &mut Sink,
) -> Option<usize> {
    let per_row = layout.slots.len() + 1;
    let mut tokens = Tokens::new(bytes);
    let mut events = Events::default();
    let mut end = 0;
    let mut left = n as usize;
    while left > 0 {
        let rows = left.min(CHUNK_ROWS);
        let used = rows * per_row;
        while events.len() < used {
            if !tokens.push_block(&mut events) {
                return None;
            }
        }
        // Each row's last event is a newline, and there are no other newlines among them:
        // every row has its fields.
        let later = events.as_slice()[used..]
            .iter()
            .filter(|&&at| bytes[at] == b'\n')
            .count();
        if events.newlines() - later != rows {
            return None;
        }
        let typed = layout.plan.kind.is_some();
        debug_assert_eq!(
            layout.plan.reals.len() + layout.plan.of_type.len(),
            sink.floats.len()
        );
        sink.reserve_rows(rows, typed);
        for (r, row) in events.as_slice()[..used].chunks_exact(per_row).enumerate() {
            end = fast_row::<N>(bytes, row, &layout.plan, sink, r)? + 1;
        }
        // SAFETY: each of the rows returned only after writing its place r past the end of
        // every buffer (the types' when typed): `plan` holds every real-valued buffer.
        unsafe { sink.commit_rows(rows, typed) };
        events.consume(used, later);
        left -= rows;
    }
    match tokens.first_stray() {
        Some(at) if at < end => None,
        _ => Some(end),
    }
}

/// Rows whose events [`fast_rows_with`] gathers before reading them.
const CHUNK_ROWS: usize = 256;

/// One row of the plain form from the positions of its events (its fields' starts, then its
/// newline), no other event of which is a newline, into place `r` past the end of every
/// buffer of `sink` (the types' when the dump has them): the position of the newline, or
/// `None` when the row is not of that form.
#[inline(always)]
fn fast_row<N: Numbers>(
    bytes: &[u8],
    row: &[usize],
    plan: &RowPlan,
    sink: &mut Sink,
    r: usize,
) -> Option<usize> {
    let newline = *row.last()?;
    if bytes[newline] != b'\n' {
        return None;
    }
    sink.id.spare_capacity_mut()[r].write(N::uint(&bytes[row[plan.id]..])?);
    let kind = match plan.kind {
        Some(i) => *sink.kind.spare_capacity_mut()[r].write(N::int(&bytes[row[i]..])?),
        None => UNTYPED,
    };
    for &(i, k) in &plan.reals {
        sink.floats[k].spare_capacity_mut()[r].write(N::real(&bytes[row[i]..])?);
    }
    for &(i, k) in &plan.of_type {
        let v = if kind == plan.row_type {
            N::real(&bytes[row[i]..])?
        } else {
            f64::NAN
        };
        sink.floats[k].spare_capacity_mut()[r].write(v);
    }
    Some(newline)
}

/// Converts the number `field` starts with into `slot`'s buffer (a skipped column's is
/// checked and dropped); the bytes it took.
#[inline(always)]
fn convert(slot: Slot, field: &[u8], sink: &mut Sink) -> Option<usize> {
    Some(match slot {
        Slot::Float(k) | Slot::OfType(k) => {
            let (v, used) = parse_f64(field)?;
            sink.floats[k].push(v);
            used
        }
        Slot::Skip => parse_f64(field)?.1,
        Slot::Id => {
            let (v, used) = parse_uint(field)?;
            sink.id.push(v);
            used
        }
        Slot::Type => {
            let (v, used) = parse_int(field)?;
            sink.kind.push(v);
            used
        }
    })
}

#[inline(always)]
fn is_blank(b: u8) -> bool {
    b == b' ' || b == b'\t'
}

/// One row from `pos`; the position after its newline, or `None` when anything is off.
#[inline]
fn parse_row(bytes: &[u8], mut pos: usize, slots: &[Slot], sink: &mut Sink) -> Option<usize> {
    for slot in slots {
        while pos < bytes.len() && is_blank(bytes[pos]) {
            pos += 1;
        }
        pos += convert(*slot, bytes.get(pos..)?, sink)?;
        if !matches!(bytes.get(pos), Some(b' ' | b'\t' | b'\r' | b'\n')) {
            return None;
        }
    }
    while matches!(bytes.get(pos), Some(b' ' | b'\t' | b'\r')) {
        pos += 1;
    }
    (bytes.get(pos) == Some(&b'\n')).then_some(pos + 1)
}

/// After `n` rows: the end of the text, trailing blank space, or the next header.
fn check_end(bytes: &[u8], pos: usize, n: u64, line: u64) -> Result<usize, ParseError> {
    let rest = &bytes[pos..];
    if rest.starts_with(b"ITEM:") {
        Ok(pos)
    } else if rest.iter().all(u8::is_ascii_whitespace) {
        Ok(bytes.len())
    } else {
        Err(ParseError::new(
            line + n,
            ParseErrorKind::TooManyRows { expected: n },
        ))
    }
}

/// What is wrong with the row at `start` (row `r` of `n`, at `line`).
fn diagnose(bytes: &[u8], start: usize, layout: &Layout, n: u64, r: u64, line: u64) -> ParseError {
    let at = |kind| ParseError::new(line, kind);
    let rest = &bytes[start..];
    let Some(end) = memchr::memchr(b'\n', rest) else {
        return at(ParseErrorKind::Truncated {
            expected: n,
            found: r,
        });
    };
    let row = &rest[..end];
    if row.starts_with(b"ITEM:") {
        return at(ParseErrorKind::TooFewRows {
            expected: n,
            found: r,
        });
    }
    let shown = describe(row);
    if shown.starts_with("binary") {
        return at(ParseErrorKind::Header {
            expected: "an atom row",
            found: shown,
        });
    }
    let fields: Vec<&[u8]> = row
        .split(|&b| is_blank(b) || b == b'\r')
        .filter(|f| !f.is_empty())
        .collect();
    for (field, (slot, name)) in fields.iter().zip(layout.slots.iter().zip(&layout.names)) {
        if let Some(kind) = field_error(field, *slot, name) {
            return at(kind);
        }
    }
    at(ParseErrorKind::FieldCount {
        expected: layout.slots.len(),
        found: fields.len(),
    })
}

/// What is wrong with one field, if anything.
fn field_error(field: &[u8], slot: Slot, column: &str) -> Option<ParseErrorKind> {
    let text = String::from_utf8_lossy(&field[..field.len().min(40)]).into_owned();
    let column = column.to_string();
    match slot {
        Slot::Float(_) | Slot::OfType(_) | Slot::Skip => {
            match fast_float2::parse::<f64, _>(field) {
                Ok(v) if v.is_finite() => None,
                Ok(_) => Some(ParseErrorKind::NonFinite { column, text }),
                Err(_) => Some(ParseErrorKind::BadNumber { column, text }),
            }
        }
        Slot::Id => match parse_uint(field) {
            Some((_, used)) if used == field.len() => None,
            _ => Some(ParseErrorKind::BadInteger { column, text }),
        },
        Slot::Type => match parse_int(field) {
            Some((_, used)) if used == field.len() => None,
            _ => Some(ParseErrorKind::BadInteger { column, text }),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n3\n\
        ITEM: BOX BOUNDS pp ff pp\n0 10\n0 20\n-0.5 0.5\n";

    fn frame_of(text: &str) -> Result<Frame, ParseError> {
        let mut f = Frame::default();
        parse_frame(text.as_bytes(), 1, &mut f).map(|_| f)
    }

    fn err_of(text: &str) -> ParseError {
        frame_of(text).expect_err("bad input must fail")
    }

    /// The rows of a frame by both readers: (fast, checked), with the position after them.
    #[allow(clippy::type_complexity)]
    fn both_readers(
        text: &str,
        wanted: &Wanted,
    ) -> (Option<(usize, Sink)>, Result<(usize, Sink), ParseError>) {
        let header = parse_header(text.as_bytes(), 1).unwrap();
        let layout = Layout::new(&header.columns, wanted).unwrap();
        let body = &text.as_bytes()[header.len..];
        let mut fast = Sink::new(&layout, &mut Vec::new(), &mut Default::default());
        let mut checked = Sink::new(&layout, &mut Vec::new(), &mut Default::default());
        let end = fast_rows(body, header.natoms, &layout, &mut fast);
        let rows = RowText {
            bytes: body,
            n: header.natoms,
            first_line: 1,
        };
        let end2 = checked_rows(rows, &layout, &mut checked);
        // The byte-wise numbers (other CPUs) take the same rows to the same values.
        let mut bytewise = Sink::new(&layout, &mut Vec::new(), &mut Default::default());
        let end3 = fast_rows_with::<Bytewise>(body, header.natoms, &layout, &mut bytewise);
        assert_eq!(end3, end);
        assert!(end.is_none() || same_values(&fast, &bytewise));
        (end.map(|e| (e, fast)), end2.map(|e| (e, checked)))
    }

    fn same_values(a: &Sink, b: &Sink) -> bool {
        let bits = |s: &Sink| -> Vec<Vec<u64>> {
            s.floats
                .iter()
                .map(|f| f.iter().map(|v| v.to_bits()).collect())
                .collect()
        };
        a.id == b.id && a.kind == b.kind && bits(a) == bits(b)
    }

    /// The reading of a run of eq. 4.1 with plough type 2: x, y, the plough's forces.
    fn pipeline_wanted() -> Wanted {
        Wanted {
            axes: [true, true, false],
            velocities: false,
            forces: ForceRows::OfType(2),
            extras: Some(vec!["p".into()]),
        }
    }

    #[test]
    fn the_fast_reader_agrees_with_the_checked_one_and_is_taken_on_plain_rows() {
        let mut s = 0x853c_49e6_748f_ea9b_u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 33
        };
        for case in 0..300 {
            // Most frames fit one chunk of rows; some span several.
            let n = 1 + next() % if case % 10 == 0 { 900 } else { 40 };
            let mut text = format!(
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n\
                 0 1\n0 1\n0 1\nITEM: ATOMS fx type id x y z vx p radius\n"
            );
            let gap = ["\t", " ", "  "][case % 3];
            for id in 1..=n {
                let v = |s: u64| (s as f64 / 7e3 - 150.0) * 10f64.powi((s % 9) as i32 - 4);
                let row: Vec<String> = vec![
                    crate::dump::write::c_general(v(next()), 6),
                    (1 + next() % 2).to_string(),
                    id.to_string(),
                    crate::dump::write::c_general(v(next()), 6),
                    crate::dump::write::c_exp(v(next()), 16),
                    "0".into(),
                    format!("{}", v(next())),
                    format!("{:.3}", v(next())),
                    "0.335".into(),
                ];
                text += &row.join(gap);
                text += [" \n", "\n"][case % 2];
            }
            for wanted in [Wanted::default(), pipeline_wanted()] {
                let (fast, checked) = both_readers(&text, &wanted);
                let (end, checked) = checked.unwrap();
                let (fast_end, fast) = fast.expect("plain rows take the fast reader");
                assert_eq!(fast_end, end);
                assert!(same_values(&fast, &checked), "{text}");
            }
        }
    }

    #[test]
    fn short_rows_over_many_chunks_take_the_fast_reader() {
        // Several rows per block, so chunks end inside blocks.
        for n in [255, 256, 257, 1000] {
            let mut text = format!(
                "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n\
                 0 1\n0 1\n0 1\nITEM: ATOMS id x y\n"
            );
            for id in 1..=n {
                text += &format!("{id} {} -{}\n", id % 7, id % 3);
            }
            let (fast, checked) = both_readers(&text, &Wanted::default());
            let (end, checked) = checked.unwrap();
            let (fast_end, fast) = fast.expect("plain rows take the fast reader");
            assert_eq!((fast_end, fast.id.len()), (end, n));
            assert!(same_values(&fast, &checked));
        }
    }

    /// A radius or diameter ≤ 0 is an error at its line, by either reader (the second
    /// frame's rows take the checked one: a tab).
    #[test]
    fn radii_not_above_zero_are_errors_at_their_line() {
        for (column, bad, value) in [("radius", "0", 0.0), ("diameter", "-0.5", -0.5)] {
            for sep in [" ", "\t"] {
                let text = format!(
                    "{HEAD}ITEM: ATOMS id type x y {column}\n1 1 0.5 0.5 0.3\n\
                     2 1 1.5{sep}0.5 {bad}\n3 2 2.5 0.5 0.3\n"
                );
                let e = err_of(&text);
                assert_eq!(e.line, 11, "{e}");
                assert_eq!(
                    e.kind,
                    ParseErrorKind::BadRadius {
                        column: column.to_string(),
                        value
                    }
                );
            }
        }
        let ok = format!("{HEAD}ITEM: ATOMS id x y radius\n1 0.5 0.5 0.3\n2 1 1 1e-9\n3 2 2 5\n");
        assert!(frame_of(&ok).is_ok());
    }

    #[test]
    fn a_short_row_and_a_blank_line_are_not_one_row() {
        // Row 2 lacks its last (unconverted) field and a blank line follows it: the row and
        // the blank line have as many events as a row, the second newline falling where
        // the missing field would be.
        let text = format!(
            "{HEAD}ITEM: ATOMS id type x y z vx\n1 1 0.5 0.5 0 3\n2 1 1.5 0.5 0\n\n3 1 2.5 0.5 0 3\n"
        );
        let (fast, checked) = both_readers(&text, &pipeline_wanted());
        assert!(fast.is_none());
        assert!(checked.is_err());
    }

    #[test]
    fn rows_out_of_the_plain_form_go_to_the_checked_reader() {
        let ok = format!("{HEAD}ITEM: ATOMS id type x y\n1 1 0.5 0.5\n2 1 1.5 0.5\n3 2 2.5 0.5\n");
        assert!(both_readers(&ok, &Wanted::default()).0.is_some());
        for (from, to) in [
            ("\n2 1", "\r\n2 1"),
            ("\n2 1", "\n\n2 1"),
            ("2 1 1.5", "2 1 +1.5"),
            ("0.5\n3", "0.5 \t \n 3"),
        ] {
            let text = ok.replace(from, to);
            match both_readers(&text, &Wanted::default()) {
                (Some((end, f)), Ok((end2, checked))) => {
                    assert!(end == end2 && same_values(&f, &checked), "{to:?}")
                }
                (None, checked) => assert!(
                    to.contains('\r') || (to.contains("\n\n") && checked.is_err()),
                    "{to:?}"
                ),
                (Some(_), Err(e)) => panic!("{to:?}: only the checked reader fails: {e}"),
            }
        }
    }

    #[test]
    fn unwanted_columns_are_skipped_but_checked_for_stray_characters() {
        let text = format!(
            "{HEAD}ITEM: ATOMS id type x y z vx vy fx fy p q\n\
             1 1 0.5 0.25 9 1 2 3 4 5 6\n2 2 1.5 0.75 9 1 2 -3 -4 5 6\n3 1 2.5 1 9 1 2 3 4 5 6\n"
        );
        let mut f = Frame::default();
        parse_frame_wanted(text.as_bytes(), 1, &mut f, &pipeline_wanted()).unwrap();
        assert_eq!(
            f.pos,
            [vec![0.5, 1.5, 2.5], vec![0.25, 0.75, 1.0], vec![0.0; 3]]
        );
        assert!(f.vel.is_none());
        let force = f.force.as_ref().unwrap();
        assert!(force[0][0].is_nan() && force[1][2].is_nan() && force[2][1] == 0.0);
        assert_eq!((force[0][1], force[1][1]), (-3.0, -4.0));
        assert_eq!(f.extra("p"), Some(&[5.0; 3][..]));
        assert!(f.extra("q").is_none());
        for (token, msg) in [
            ("nan", "column `z`: `nan` is not a finite"),
            ("-inf", "column `z`: `-inf` is not a finite"),
            ("x", "column `z`: `x` is not a number"),
        ] {
            let text = text.replace(" 9 1 2 -3", &format!(" {token} 1 2 -3"));
            let e = parse_frame_wanted(text.as_bytes(), 1, &mut f, &pipeline_wanted())
                .expect_err(token);
            assert_eq!(e.line, 11, "{e}");
            assert!(e.to_string().contains(msg), "{e}");
        }
        // A malformed number of number characters in a skipped column is not converted.
        let odd = text.replace(" 9 1 2 -3", " 9 1.2.3 2 -3");
        assert!(parse_frame_wanted(odd.as_bytes(), 1, &mut f, &pipeline_wanted()).is_ok());
        assert!(parse_frame(odd.as_bytes(), 1, &mut f).is_err());
    }

    #[test]
    fn columns_in_any_order_with_extras() {
        let text = format!(
            "{HEAD}ITEM: ATOMS vy y c_p[1] id diameter x vx type \n\
             -1.5 2.5e+00 7 3 0.67 1.25 0.5 2 \n0 4 8 1 0.47 9.75 -2 1 \n1e-3 0 9 2 1 0 0 1 \n"
        );
        let f = frame_of(&text).unwrap();
        assert_eq!(f.timestep, 100);
        assert_eq!(f.id, [3, 1, 2]);
        assert_eq!(f.kind, [2, 1, 1]);
        assert_eq!(
            f.pos,
            [vec![1.25, 9.75, 0.0], vec![2.5, 4.0, 0.0], vec![0.0; 3]]
        );
        assert_eq!(f.vel.as_ref().unwrap()[1], [-1.5, 0.0, 1e-3]);
        assert_eq!(f.vel.as_ref().unwrap()[2], [0.0; 3]);
        assert_eq!(f.radius.as_deref(), Some(&[0.335, 0.235, 0.5][..]));
        assert_eq!(f.extra("c_p[1]"), Some(&[7.0, 8.0, 9.0][..]));
        assert!(f.force.is_none());
        assert_eq!(f.columns.len(), 8);
    }

    #[test]
    fn scaled_triclinic_positions_become_absolute() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n\
            ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 12.5 2\n-1 10 0.5\n0 4 -1\n\
            ITEM: ATOMS id xs ys zs\n1 0.5 0.5 0.25\n";
        let f = frame_of(text).unwrap();
        // xy = 2, xz = 0.5, yz = -1; box [0, 10] × [0, 10] × [0, 4] inside those bounds.
        let expected = [0.5 * 10.0 + 0.5 * 2.0 + 0.25 * 0.5, 5.0 - 0.25, 1.0];
        for (p, e) in f.pos.iter().zip(expected) {
            assert!((p[0] - e).abs() < 1e-12, "{:?}", f.pos);
        }
        assert_eq!(f.kind, [1]);
    }

    #[test]
    fn lone_components_are_kept_as_extras() {
        let text = format!(
            "{HEAD}ITEM: ATOMS id x y vx fz xu\n1 1 1 5 6 11\n2 2 2 5 6 12\n3 3 3 5 6 13\n"
        );
        let f = frame_of(&text).unwrap();
        assert!(f.vel.is_none() && f.force.is_none());
        assert_eq!(f.extra("vx"), Some(&[5.0; 3][..]));
        assert_eq!(f.extra("xu"), Some(&[11.0, 12.0, 13.0][..]));
    }

    #[test]
    fn consecutive_frames_and_buffer_reuse() {
        let one = format!("{HEAD}ITEM: ATOMS id x y z radius\n1 1 1 0 1\n2 2 2 0 1\n3 3 3 0 1\n");
        let two = one
            .replace("\n100\n", "\n200\n")
            .replace(" radius", "")
            .replace(" 0 1\n", " 0\n");
        let text = format!("{one}{two}");
        let mut f = Frame::default();
        let used = parse_frame(text.as_bytes(), 1, &mut f).unwrap();
        assert_eq!(
            (used, f.timestep, f.radius.is_some()),
            (one.len(), 100, true)
        );
        let used2 = parse_frame(&text.as_bytes()[used..], 13, &mut f).unwrap();
        assert_eq!((used + used2, f.timestep), (text.len(), 200));
        assert!(f.radius.is_none());
        assert_eq!(f.pos[1], [1.0, 2.0, 3.0]);
    }

    #[test]
    fn bad_rows_name_their_line() {
        let ok = format!("{HEAD}ITEM: ATOMS id type x y\n1 1 0.5 0.5\n2 1 1.5 0.5\n3 1 2.5 0.5\n");
        assert!(frame_of(&ok).is_ok());
        let cases: [(&str, &str, u64, &str); 8] = [
            ("2 1 1.5 0.5\n", "2 1 1.5 0.5x\n", 11, "not a number"),
            ("2 1 1.5 0.5\n", "2 1 nan 0.5\n", 11, "not a finite"),
            ("2 1 1.5 0.5\n", "2 1 1.5 -inf\n", 11, "not a finite"),
            ("2 1 1.5 0.5\n", "2 1.0 1.5 0.5\n", 11, "not an integer"),
            ("2 1 1.5 0.5\n", "-2 1 1.5 0.5\n", 11, "not an integer"),
            ("2 1 1.5 0.5\n", "2 1 1.5\n", 11, "holds 3 values"),
            ("2 1 1.5 0.5\n", "2 1 1.5 0.5 7\n", 11, "holds 5 values"),
            (
                "2 1 1.5 0.5\n",
                "1 1 1.5 0.5\n",
                11,
                "appears twice (first at line 10)",
            ),
        ];
        for (from, to, line, msg) in cases {
            let e = err_of(&ok.replace(from, to));
            assert_eq!(e.line, line, "{to}: {e}");
            assert!(e.to_string().contains(msg), "{to}: {e}");
        }
    }

    #[test]
    fn counts_that_disagree_with_the_rows() {
        let ok = format!("{HEAD}ITEM: ATOMS id x y\n1 0.5 0.5\n2 1.5 0.5\n3 2.5 0.5\n");
        let e = err_of(&ok[..ok.len() - 1]);
        assert!(e.is_truncation() && e.line == 12, "{e}");
        let e = err_of(&ok[..ok.len() - 5]);
        assert!(e.is_truncation(), "{e}");
        let e = err_of(&ok.replace("\n3 2.5 0.5\n", "\n"));
        assert!(
            e.is_truncation() && e.to_string().contains("after 2 complete rows"),
            "{e}"
        );
        let e = err_of(&format!("{ok}4 0 0\n"));
        assert_eq!(e.kind, ParseErrorKind::TooManyRows { expected: 3 });
        assert_eq!(e.line, 13);
        let short = ok.replace("\n3 2.5 0.5\n", "\n");
        let e = err_of(&format!("{short}{ok}"));
        assert_eq!(
            e.kind,
            ParseErrorKind::TooFewRows {
                expected: 3,
                found: 2
            }
        );
        assert_eq!(e.line, 12);
        let huge = ok.replace("ATOMS\n3\n", "ATOMS\n1000000000000000\n");
        let e = err_of(&huge);
        assert!(
            e.is_truncation() && e.to_string().contains("1000000000000000"),
            "{e}"
        );
        assert!(frame_of(&format!("{ok}\n  \n")).is_ok());
    }

    #[test]
    fn missing_columns_list_what_is_there() {
        let e = err_of(&format!("{HEAD}ITEM: ATOMS type x z\n"));
        assert_eq!(e.line, 9);
        let msg = e.to_string();
        assert!(
            msg.contains("`id` and positions") && msg.contains("type x z"),
            "{msg}"
        );
        let e = err_of(&format!("{HEAD}ITEM: ATOMS id x x y\n"));
        assert_eq!(e.kind, ParseErrorKind::DuplicateColumn("x".into()));
    }

    #[test]
    fn duplicates_found_by_bitmap_and_by_sort() {
        assert_eq!(first_duplicate(&[5, 1, 9, 1, 5]), Some((1, 3)));
        assert_eq!(first_duplicate(&[1 << 60, 3, 1 << 60]), Some((0, 2)));
        assert_eq!(first_duplicate(&[1 << 60, 3, 7]), None);
        assert_eq!(first_duplicate(&[]), None);
    }
}
