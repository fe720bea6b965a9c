//! Legends drawn in their own area beside or below the plot area, never over the data: entries
//! flow left to right and wrap to a new row when the area is full (so a narrow column holds one
//! entry per row, a wide strip several).

use super::{DrawResult, FONT};
use plotters::coord::Shift;
use plotters::prelude::*;

/// How an entry's sample is drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Sample {
    /// A line of this colour and width (px).
    Line(RGBColor, u32),
    /// A filled circle.
    Marker(RGBColor),
}

/// One legend entry.
#[derive(Debug, Clone)]
pub(super) struct Entry {
    pub label: String,
    pub sample: Sample,
}

/// Legend text size (px).
pub(super) const LEGEND_FONT: u32 = 15;
/// Height of a legend row (px).
pub(super) const ROW: u32 = 24;
/// Width of an entry's sample and the gap after it (px).
const SAMPLE: u32 = 34;
/// Gap between entries on a row (px).
const GAP: u32 = 22;

/// An estimate of a label's width in pixels at `LEGEND_FONT` (DejaVu Sans averages about
/// 0.6 em a character), the same for the layout and the drawing.
pub(super) fn text_width(label: &str) -> u32 {
    (0.6 * LEGEND_FONT as f64 * label.chars().count() as f64).ceil() as u32
}

fn entry_width(e: &Entry) -> u32 {
    SAMPLE + text_width(&e.label)
}

/// The (row, x offset) of each entry when the rows are `width` px wide.
fn placements(entries: &[Entry], width: u32) -> Vec<(u32, u32)> {
    let (mut row, mut x) = (0, 0);
    entries
        .iter()
        .map(|e| {
            let w = entry_width(e);
            if x > 0 && x + w > width {
                (row, x) = (row + 1, 0);
            }
            let at = (row, x);
            x += w + GAP;
            at
        })
        .collect()
}

/// How many rows the entries take in `width` px.
pub(super) fn rows(entries: &[Entry], width: u32) -> u32 {
    placements(entries, width)
        .last()
        .map_or(0, |&(row, _)| row + 1)
}

/// The width of the widest entry (px): a legend column this wide holds every label.
pub(super) fn widest(entries: &[Entry]) -> u32 {
    entries.iter().map(entry_width).max().unwrap_or(0)
}

/// Draws the entries in `area`, from its top left.
pub(super) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let style = (FONT, LEGEND_FONT).into_font().color(&BLACK);
    let width = area.dim_in_pixel().0;
    for (e, (row, x)) in entries.iter().zip(placements(entries, width)) {
        let (x, y) = (x as i32, (row * ROW + ROW / 2) as i32);
        match e.sample {
            Sample::Line(c, w) => {
                area.draw(&PathElement::new([(x, y), (x + 26, y)], c.stroke_width(w)))?
            }
            Sample::Marker(c) => area.draw(&Circle::new((x + 13, y), 5, c.filled()))?,
        }
        area.draw(&Text::new(
            e.label.clone(),
            (x + SAMPLE as i32, y - LEGEND_FONT as i32 / 2 - 1),
            style.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(label: &str) -> Entry {
        Entry {
            label: label.into(),
            sample: Sample::Marker(BLACK),
        }
    }

    #[test]
    fn entries_wrap_when_the_row_is_full() {
        let e = [
            entry("plough"),
            entry("free surface"),
            entry("yield boundary"),
        ];
        assert_eq!(rows(&e, 2000), 1);
        assert_eq!(rows(&e, widest(&e)), 3);
        assert_eq!(rows(&[], 100), 0);
        let p = placements(&e, 2000);
        assert!(p[1].1 >= entry_width(&e[0]) && p[2].1 > p[1].1);
    }
}
