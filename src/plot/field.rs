//! Maps of a grid field (Figs. 5, 6, 13, 14, 16): valid nodes coloured, masked nodes (NaN or
//! not valid) in the mask grey, the plough's face drawn, and lines over the field (the yield
//! boundary |D| = |D|_c as a contour, the free surface).
//!
//! A map is drawn at 1:1 aspect (one data unit spans as many pixels along X as along Y, so a
//! 50° blade looks 50°): the canvas is 1000 px wide and as tall as the field needs. Under the
//! plot area come the colour bar (horizontal, so that a wide, flat field keeps a readable bar)
//! and the legend, neither over the data.
//!
//! The colour range is the 1st–99th percentile of the drawn values (symmetric about 0 for a
//! field of both signs), and the colour bar says so when it clips: one pressure spike at the
//! tip would otherwise darken the whole map. Quantiles rather than a log scale, because the
//! fields are zero (p at the free surface) or of both signs (V, D_xy, tr D) in places a log
//! cannot show, and one rule for every map keeps them comparable.

use super::legend::{self, Entry, Sample};
use super::{Areas, AreasResult, DrawResult, FONT, Labels, Legended, Segment, cell, render_at};
use crate::grid::Grid;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::{Path, PathBuf};

/// What a field map shows.
#[derive(Debug, Clone)]
pub struct FieldMap<'a> {
    pub grid: &'a Grid,
    /// Values per node; NaN where masked (drawn in the mask grey, like invalid nodes).
    pub values: &'a [f64],
    pub valid: &'a [bool],
    /// Title, X and Y axis labels (with units).
    pub labels: Labels,
    /// The colour bar's label (with units).
    pub bar: String,
    /// The plough face: its angle α in degrees and the height of the blade's top.
    pub plough: Option<(f64, f64)>,
    /// Lines to draw over the field (the yield boundary, the free surface).
    pub overlays: Vec<Overlay>,
}

/// A line drawn over a map: one or more polylines under one legend label.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    pub label: String,
    pub paths: Vec<Vec<(f64, f64)>>,
}

impl Overlay {
    /// A line through `points`, broken where a point is missing (`None`).
    pub fn broken_line(
        label: String,
        points: impl IntoIterator<Item = Option<(f64, f64)>>,
    ) -> Self {
        let mut paths: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for p in points {
            match (p, paths.last_mut()) {
                (Some(p), Some(path)) => path.push(p),
                (None, Some(path)) if !path.is_empty() => paths.push(Vec::new()),
                _ => {}
            }
        }
        paths.retain(|p| !p.is_empty());
        Overlay { label, paths }
    }

    /// The segments of a contour (`plot::contour`).
    pub fn segments(label: String, segments: &[Segment]) -> Self {
        Overlay {
            label,
            paths: segments.iter().map(|s| s.to_vec()).collect(),
        }
    }
}

/// Writes `STEM.png` and `STEM.svg` of a field map.
pub fn field_map(stem: &Path, map: &FieldMap) -> anyhow::Result<Vec<PathBuf>> {
    anyhow::ensure!(
        map.values.len() == map.grid.len() && map.valid.len() == map.grid.len(),
        "{}: field and grid sizes differ",
        stem.display()
    );
    anyhow::ensure!(
        map.grid.nx > 0 && map.grid.ny > 0,
        "{}: an empty grid",
        stem.display()
    );
    render_at(stem, map.layout().size, map)
}

/// The colour of masked nodes.
pub(super) const MASK: RGBColor = RGBColor(200, 200, 200);
/// The quantiles the colour range spans.
const CLIP: (f64, f64) = (0.01, 0.99);

/// The `p`-quantile of sorted values, interpolated between order statistics (numpy's and R's
/// default, type 7).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    let at = p * (sorted.len() - 1) as f64;
    let (i, t) = (at.floor() as usize, at.fract());
    match sorted.get(i + 1) {
        Some(next) => sorted[i] + t * (next - sorted[i]),
        None => sorted[i],
    }
}

/// Colour scale: viridis for a field of one sign, blue–white–red symmetric about 0 otherwise;
/// over the 1st–99th percentile of the drawn values (`clipped` when some lie outside).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale {
    lo: f64,
    hi: f64,
    diverging: bool,
    clipped: bool,
}

impl Scale {
    fn of(values: &[f64], valid: &[bool]) -> Scale {
        let mut v: Vec<f64> = values
            .iter()
            .zip(valid)
            .filter(|(v, ok)| **ok && v.is_finite())
            .map(|(v, _)| *v)
            .collect();
        v.sort_by(f64::total_cmp);
        let (Some(&min), Some(&max)) = (v.first(), v.last()) else {
            return Scale {
                lo: 0.0,
                hi: 1.0,
                diverging: false,
                clipped: false,
            };
        };
        let (mut lo, mut hi) = (quantile(&v, CLIP.0), quantile(&v, CLIP.1));
        if hi <= lo {
            (lo, hi) = (min, max);
        }
        let diverging = lo < 0.0 && hi > 0.0;
        if diverging {
            let m = lo.abs().max(hi);
            (lo, hi) = (-m, m);
        } else if hi <= lo {
            (lo, hi) = (lo - 0.5, hi + 0.5);
        }
        Scale {
            lo,
            hi,
            diverging,
            clipped: min < lo || max > hi,
        }
    }

    fn colour(&self, v: f64) -> RGBColor {
        let s = ((v - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0);
        if self.diverging {
            // 0 → blue, 0.5 → white, 1 → red.
            let (r, g, b) = if s < 0.5 {
                let t = s / 0.5;
                (59.0 + t * 196.0, 76.0 + t * 179.0, 192.0 + t * 63.0)
            } else {
                let t = (s - 0.5) / 0.5;
                (255.0 - t * 75.0, 255.0 - t * 251.0, 255.0 - t * 217.0)
            };
            RGBColor(r as u8, g as u8, b as u8)
        } else {
            ViridisRGB::get_color_normalized(s as f32, 0.0, 1.0)
        }
    }
}

/// Pixel sizes of a map's parts.
const MAP_WIDTH: u32 = 1000;
const PAD: u32 = 14;
const CAPTION: u32 = 44;
const X_AXIS: u32 = 48;
const Y_AXIS: u32 = 70;
/// Room right of the plot area for the last X tick label.
const RIGHT: u32 = 30;
const MAX_PLOT_HEIGHT: u32 = 640;
/// The colour bar's strip: the bar, its tick labels and its label.
const BAR_STRIP: u32 = 70;
/// The colour bar's least width (a narrow plot's bar is wider than the plot).
const MIN_BAR_WIDTH: u32 = 480;

/// Where a map's parts go (px): the canvas, the plot area's size (1:1 with the data) and the
/// legend's rows.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    size: (u32, u32),
    plot: (u32, u32),
    legend_rows: u32,
}

impl FieldMap<'_> {
    /// The data extent: the nodes' cells, [x0, x1] × [y0, y1].
    fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let g = self.grid;
        let (x0, x1) = (g.x(0) - 0.5 * g.h, g.x(g.nx.saturating_sub(1)) + 0.5 * g.h);
        let (y0, y1) = (g.y(0) - 0.5 * g.h, g.y(g.ny.saturating_sub(1)) + 0.5 * g.h);
        ((x0, x1), (y0, y1))
    }

    fn layout(&self) -> Layout {
        let ((x0, x1), (y0, y1)) = self.extent();
        let (dx, dy) = (x1 - x0, y1 - y0);
        let wide = (MAP_WIDTH - PAD - Y_AXIS - RIGHT) as f64;
        let (pw, ph) = if wide * dy / dx <= MAX_PLOT_HEIGHT as f64 {
            (wide, wide * dy / dx)
        } else {
            (MAX_PLOT_HEIGHT as f64 * dx / dy, MAX_PLOT_HEIGHT as f64)
        };
        let plot = (pw.round().max(1.0) as u32, ph.round().max(1.0) as u32);
        let legend_rows = legend::rows(&self.entries(), plot.0);
        let below = plot.1 + X_AXIS + BAR_STRIP + 8 + legend_rows * legend::ROW;
        Layout {
            size: (MAP_WIDTH, CAPTION + below + PAD),
            plot,
            legend_rows,
        }
    }

    /// The legend: the plough, then each overlay.
    fn entries(&self) -> Vec<Entry> {
        let plough = self.plough.map(|_| Entry {
            label: "plough".into(),
            sample: Sample::Line(BLACK, 4),
        });
        let lines = self.overlays.iter().enumerate().map(|(k, o)| Entry {
            label: o.label.clone(),
            sample: Sample::Line(OVERLAY_COLOURS[k % OVERLAY_COLOURS.len()], 2),
        });
        plough.into_iter().chain(lines).collect()
    }

    /// The colour bar's label, saying when the range clips.
    fn bar_label(&self, scale: Scale) -> String {
        if scale.clipped {
            format!("{}, clipped at 1st–99th pct", self.bar)
        } else {
            self.bar.clone()
        }
    }
}

/// The parts of a polyline inside the rectangle `[x0, x1] × [y0, y1]` (Liang–Barsky on each
/// piece): plotters would pin points outside the plot area to its edge and draw along it.
fn clip(
    path: &[(f64, f64)],
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        let inside = [
            (-dx, a.0 - x0),
            (dx, x1 - a.0),
            (-dy, a.1 - y0),
            (dy, y1 - a.1),
        ]
        .into_iter()
        .all(|(p, q)| {
            if p == 0.0 {
                return q >= 0.0;
            }
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            t0 <= t1
        });
        if !inside {
            open = false;
            continue;
        }
        let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
        if !open || t0 > 0.0 {
            out.push(vec![at(t0)]);
        }
        if let Some(last) = out.last_mut() {
            last.push(at(t1));
        }
        open = t1 >= 1.0;
    }
    out
}

/// Colours of the overlays, in order (the free surface, the yield boundary).
const OVERLAY_COLOURS: [RGBColor; 3] = [RGBColor(255, 0, 255), RGBColor(230, 0, 0), CYAN];

impl Legended for FieldMap<'_> {
    fn draw_areas<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> AreasResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let g = self.grid;
        let lay = self.layout();
        let scale = Scale::of(self.values, self.valid);
        let ((x0, x1), (y0, y1)) = self.extent();
        root.draw(&Text::new(
            self.labels.title.clone(),
            ((PAD + Y_AXIS) as i32, 12),
            (FONT, 22).into_font(),
        ))?;
        let area = root
            .clone()
            .shrink((PAD, CAPTION), (Y_AXIS + lay.plot.0, lay.plot.1 + X_AXIS));
        let mut chart = ChartBuilder::on(&area)
            .set_label_area_size(LabelAreaPosition::Left, Y_AXIS)
            .set_label_area_size(LabelAreaPosition::Bottom, X_AXIS)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        // about one tick label per 90 px along X and per 45 px along Y
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels((lay.plot.0 / 90).max(2) as usize)
            .y_labels((lay.plot.1 / 45).max(2) as usize)
            .x_desc(&self.labels.x)
            .y_desc(&self.labels.y)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()?;
        chart.plotting_area().fill(&MASK)?;
        chart.draw_series(
            (0..g.len())
                .filter(|&k| self.valid[k] && self.values[k].is_finite())
                .map(|k| {
                    let (ix, iy) = g.coords(k);
                    Rectangle::new(cell(g, ix, iy), scale.colour(self.values[k]).filled())
                }),
        )?;
        if let Some((alpha, top)) = self.plough {
            let cot = 1.0 / alpha.to_radians().tan();
            for piece in clip(&[(0.0, 0.0), (-top * cot, top)], self.extent()) {
                chart.draw_series(std::iter::once(PathElement::new(
                    piece,
                    BLACK.stroke_width(4),
                )))?;
            }
        }
        for (k, o) in self.overlays.iter().enumerate() {
            let colour = OVERLAY_COLOURS[k % OVERLAY_COLOURS.len()];
            for piece in o.paths.iter().flat_map(|p| clip(p, self.extent())) {
                chart.draw_series(std::iter::once(PathElement::new(
                    piece,
                    colour.stroke_width(2),
                )))?;
            }
        }
        let under = CAPTION + lay.plot.1 + X_AXIS;
        let bar = root.clone().shrink(
            (PAD + Y_AXIS, under),
            (lay.plot.0.max(MIN_BAR_WIDTH), BAR_STRIP),
        );
        self.draw_bar(&bar, scale)?;
        let legend_area = root.clone().shrink(
            (PAD + Y_AXIS, under + BAR_STRIP + 8),
            (lay.plot.0, lay.legend_rows * legend::ROW),
        );
        legend::draw(&legend_area, &self.entries())?;
        Ok(Areas {
            plot: chart.plotting_area().get_pixel_range(),
            legend: legend_area.get_pixel_range(),
        })
    }
}

impl FieldMap<'_> {
    fn draw_bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        scale: Scale,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let mut bar = ChartBuilder::on(area)
            .margin_top(6)
            .margin_right(RIGHT)
            .x_label_area_size(BAR_STRIP - 24)
            .build_cartesian_2d(scale.lo..scale.hi, 0.0..1.0)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_y_axis()
            .x_desc(self.bar_label(scale))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .draw()?;
        let steps = 200;
        let dv = (scale.hi - scale.lo) / steps as f64;
        bar.draw_series((0..steps).map(|k| {
            let v = scale.lo + k as f64 * dv;
            Rectangle::new(
                [(v, 0.0), (v + dv, 1.0)],
                scale.colour(v + 0.5 * dv).filled(),
            )
        }))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize) -> Grid {
        Grid {
            h: 0.5,
            i0: -4,
            j0: 0,
            nx,
            ny,
        }
    }

    fn map<'a>(g: &'a Grid, values: &'a [f64], valid: &'a [bool]) -> FieldMap<'a> {
        FieldMap {
            grid: g,
            values,
            valid,
            labels: Labels {
                title: "D_xx".into(),
                x: "X".into(),
                y: "Y".into(),
            },
            bar: "D_xx (1/time)".into(),
            plough: Some((50.0, 4.0)),
            overlays: vec![Overlay::segments(
                "yield boundary".into(),
                &[[(3.0, 0.0), (4.0, 2.0)]],
            )],
        }
    }

    /// Draws `m` into an RGB buffer; returns the buffer, its width and the areas.
    fn draw(m: &FieldMap) -> (Vec<u8>, u32, Areas) {
        super::super::ensure_font();
        let size = m.layout().size;
        let mut buf = vec![0u8; (size.0 * size.1 * 3) as usize];
        let areas = {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            let areas = m.draw_areas(&root).unwrap();
            root.present().unwrap();
            areas
        };
        (buf, size.0, areas)
    }

    /// The pixel of data point (x, y).
    fn pixel(m: &FieldMap, a: &Areas, x: f64, y: f64) -> (usize, usize) {
        let ((x0, x1), (y0, y1)) = m.extent();
        let (px, py) = (&a.plot.0, &a.plot.1);
        let fx = (x - x0) / (x1 - x0) * (px.end - px.start) as f64;
        let fy = (y1 - y) / (y1 - y0) * (py.end - py.start) as f64;
        (
            (px.start as f64 + fx) as usize,
            (py.start as f64 + fy) as usize,
        )
    }

    fn rgb(buf: &[u8], width: u32, (x, y): (usize, usize)) -> RGBColor {
        let k = 3 * (y * width as usize + x);
        RGBColor(buf[k], buf[k + 1], buf[k + 2])
    }

    #[test]
    fn a_field_with_a_masked_hole_and_the_plough_is_written() {
        let g = grid(20, 10);
        let values: Vec<f64> = (0..g.len()).map(|k| (k as f64 * 0.1).sin()).collect();
        let valid: Vec<bool> = (0..g.len()).map(|k| k % 7 != 0).collect();
        let dir = tempfile::tempdir().unwrap();
        let out = field_map(&dir.path().join("dxx"), &map(&g, &values, &valid)).unwrap();
        assert!(std::fs::metadata(&out[0]).unwrap().len() > 1000);
        let svg = std::fs::read_to_string(&out[1]).unwrap();
        assert!(svg.contains("yield boundary") && svg.contains("plough"));
        assert!(Scale::of(&values, &valid).diverging);
    }

    #[test]
    fn the_plot_area_has_the_datas_aspect() {
        // wide (20 × 5) and tall (5 × 20, capped in height) fields
        for (nx, ny) in [(40, 10), (10, 40), (13, 7)] {
            let g = grid(nx, ny);
            let v = vec![1.0; g.len()];
            let ok = vec![true; g.len()];
            let m = map(&g, &v, &ok);
            let (_, _, a) = draw(&m);
            let (w, h) = (a.plot.0.end - a.plot.0.start, a.plot.1.end - a.plot.1.start);
            let data = nx as f64 / ny as f64;
            let pixels = w as f64 / h as f64;
            // the plot area is a whole number of pixels: within one pixel of exact
            assert!(
                (pixels - data).abs() <= data / h as f64 + 1.0 / h as f64,
                "{nx}×{ny}: {w}×{h}"
            );
            assert_eq!((w as u32, h as u32), m.layout().plot);
        }
    }

    #[test]
    fn nan_and_invalid_nodes_get_the_mask_colour() {
        let g = grid(20, 10);
        let mut values: Vec<f64> = (0..g.len()).map(|k| k as f64).collect();
        let mut valid = vec![true; g.len()];
        let nan = g.index(12, 7);
        values[nan] = f64::NAN;
        valid[g.index(15, 2)] = false;
        let m = FieldMap {
            plough: None,
            overlays: Vec::new(),
            ..map(&g, &values, &valid)
        };
        let (buf, width, a) = draw(&m);
        let at = |ix, iy| rgb(&buf, width, pixel(&m, &a, g.x(ix), g.y(iy)));
        assert_eq!(at(12, 7), MASK);
        assert_eq!(at(15, 2), MASK);
        assert_ne!(at(11, 7), MASK);
        assert_ne!(at(15, 3), MASK);
    }

    #[test]
    fn the_legend_lies_under_the_plot_area_not_on_it() {
        let g = grid(20, 10);
        let v = vec![1.0; g.len()];
        let ok = vec![true; g.len()];
        let m = map(&g, &v, &ok);
        let (_, _, a) = draw(&m);
        assert!(a.apart() && a.legend.1.start >= a.plot.1.end, "{a:?}");
        assert!(a.legend.1.end > a.legend.1.start);
        assert!(a.legend.1.end <= m.layout().size.1 as i32);
    }

    #[test]
    fn the_colour_range_is_the_1st_to_99th_percentile() {
        // 0, 1, …, 100 and one spike: numpy.quantile gives 1.01 and 99.99
        let mut values: Vec<f64> = (0..=100).map(f64::from).collect();
        values.push(1e6);
        values.push(f64::NAN);
        let valid = vec![true; values.len()];
        let s = Scale::of(&values, &valid);
        assert!(
            (s.lo - 1.01).abs() < 1e-12 && (s.hi - 99.99).abs() < 1e-12,
            "{s:?}"
        );
        assert!(s.clipped && !s.diverging);
        let g = grid(103, 1);
        let m = map(&g, &values, &valid);
        assert!(m.bar_label(s).ends_with("clipped at 1st–99th pct"));
        // a field of both signs: symmetric about 0 at the larger quantile
        let both: Vec<f64> = (-50..=100).map(f64::from).collect();
        let s = Scale::of(&both, &vec![true; both.len()]);
        assert!(
            s.diverging && s.hi == -s.lo && (s.hi - 98.5).abs() < 1e-9,
            "{s:?}"
        );
        // nothing outside the range (the extremes repeat): not clipped, and the label says
        // nothing
        let two: Vec<f64> = (0..200).map(|k| if k < 100 { 1.0 } else { 2.0 }).collect();
        let s = Scale::of(&two, &[true; 200]);
        assert!(!s.clipped && m.bar_label(s) == "D_xx (1/time)", "{s:?}");
    }

    #[test]
    fn lines_are_cut_at_the_plot_areas_edge() {
        let rect = ((0.0, 10.0), (0.0, 5.0));
        // inside: unchanged
        assert_eq!(
            clip(&[(1.0, 1.0), (2.0, 2.0)], rect),
            vec![vec![(1.0, 1.0), (2.0, 2.0)]]
        );
        // crossing the right edge: ends there
        assert_eq!(
            clip(&[(8.0, 1.0), (12.0, 1.0)], rect),
            vec![vec![(8.0, 1.0), (10.0, 1.0)]]
        );
        // wholly outside: nothing
        assert!(clip(&[(11.0, 1.0), (12.0, 3.0)], rect).is_empty());
        // out and back in: two pieces
        let pieces = clip(&[(5.0, 4.0), (5.0, 7.0), (6.0, 4.0)], rect);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(5.0, 4.0), (5.0, 5.0)]);
        assert!((pieces[1][0].1 - 5.0).abs() < 1e-12 && pieces[1][1] == (6.0, 4.0));
    }
}
