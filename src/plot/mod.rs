//! Plots as PNG and SVG (plotters, with an embedded DejaVu Sans so that text renders the same
//! on every machine): line charts with error bars (force against speed, Fig. 17; profiles,
//! Fig. 25), maps of grid fields with the plough and the masked region drawn (Figs. 5, 6, 13,
//! 14, 16), tornado charts of the method's knobs, and labelled scatter plots (cost against
//! error). Each plot is written to `STEM.png` and `STEM.svg` through temporary names. Legends
//! sit in their own area outside the data (`legend`).

use crate::grid::Grid;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

mod contour;
mod field;
mod legend;
mod tornado;
pub use contour::{Segment, contour};
pub use field::{FieldMap, Overlay, field_map};
pub use tornado::{Knob, Panel, tornado};

use legend::{Entry, Sample};

const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (900, 600);
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// A series of a line chart: points, optional symmetric error bars.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub errors: Option<Vec<f64>>,
    /// Draw markers only (no line).
    pub markers_only: bool,
}

impl Series {
    /// A line through `points`, without error bars.
    pub fn line(label: String, points: Vec<(f64, f64)>) -> Series {
        Series {
            label,
            points,
            errors: None,
            markers_only: false,
        }
    }

    /// The mean over several lines at each point, with their spread as error bars (markers
    /// only): `mean ± spread`.
    pub fn mean_spread(points: Vec<(f64, f64)>, spread: Vec<f64>) -> Series {
        Series {
            label: "mean ± spread".into(),
            points,
            errors: Some(spread),
            markers_only: true,
        }
    }
}

/// Axis labels and title of a chart (labels carry their units).
#[derive(Debug, Clone)]
pub struct Labels {
    pub title: String,
    pub x: String,
    pub y: String,
}

fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        plotters::style::register_font(FONT, FontStyle::Normal, bytes)
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans is a valid font"));
    });
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;
/// Where a [`Legended`] figure's data and legend went, or why it could not be drawn.
type AreasResult = Result<Areas, Box<dyn std::error::Error>>;

/// A rectangle of pixels: (x range, y range), y downwards.
type PixelRect = (std::ops::Range<i32>, std::ops::Range<i32>);

/// Something drawn the same way on any backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// A figure with its legend in an area of its own: drawing it says where the data and the
/// legend went, and a debug build checks that they share no pixel.
trait Legended {
    fn draw_areas<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> AreasResult
    where
        DB::ErrorType: 'static;
}

impl<T: Legended> Figure for T {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let areas = self.draw_areas(root)?;
        debug_assert!(areas.apart(), "the legend lies over the data: {areas:?}");
        Ok(())
    }
}

/// Draws `fig` onto a PNG and an SVG backend of the usual size.
fn render(stem: &Path, fig: &impl Figure) -> anyhow::Result<Vec<PathBuf>> {
    render_at(stem, SIZE, fig)
}

/// Draws `fig` onto a PNG and an SVG backend of `size` px, written to `STEM.png` and
/// `STEM.svg`.
fn render_at(stem: &Path, size: (u32, u32), fig: &impl Figure) -> anyhow::Result<Vec<PathBuf>> {
    ensure_font();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    // plotters encodes the PNG into a file it opens by name: a fresh private path.
    crate::util::fs::write_with(&png, |tmp: &Path| -> anyhow::Result<()> {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        fig.draw(&root)
            .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))?;
        root.present()
            .map_err(|e| anyhow::anyhow!("{}: {e}", png.display()))
    })?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        fig.draw(&root)
            .map_err(|e| anyhow::anyhow!("{}: {e}", svg.display()))?;
        root.present()
            .map_err(|e| anyhow::anyhow!("{}: {e}", svg.display()))?;
    }
    crate::util::fs::write_atomic(&svg, text.as_bytes())?;
    Ok(vec![png, svg])
}

/// The padded range of some values (a unit range around a constant).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// A line chart of several series, with error bars where given.
pub fn lines(stem: &Path, labels: &Labels, series: &[Series]) -> anyhow::Result<Vec<PathBuf>> {
    let xs = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let ys = range(series.iter().flat_map(|s| {
        s.points.iter().enumerate().flat_map(move |(k, p)| {
            let e = s.errors.as_ref().map_or(0.0, |e| e[k]);
            [p.1 - e, p.1 + e]
        })
    }));
    render(stem, &XyFigure::over(labels, series, xs, ys))
}

/// Splits `root` into the chart's area and a legend column on its right wide enough for the
/// widest entry (at most a third of the width; none without entries).
fn with_legend_column<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let w = root.dim_in_pixel().0;
    let column = if entries.is_empty() {
        0
    } else {
        (legend::widest(entries) + 24).min(w / 3)
    };
    let (chart, legend) = root.split_horizontally(w - column);
    (chart, legend.margin(64, 0, 4, 0))
}

/// A white chart over [xs] × [ys] with the title and labelled axes every x–y plot shares.
fn xy_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    labels: &Labels,
    xs: (f64, f64),
    ys: (f64, f64),
) -> Result<XyChart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&labels.title, (FONT, 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xs.0..xs.1, ys.0..ys.1)?;
    chart
        .configure_mesh()
        .x_desc(&labels.x)
        .y_desc(&labels.y)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .draw()?;
    Ok(chart)
}

type XyChart<'a, DB> = ChartContext<
    'a,
    DB,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Where a chart's data and its legend were drawn (pixels).
#[derive(Debug, Clone)]
struct Areas {
    plot: PixelRect,
    legend: PixelRect,
}

impl Areas {
    /// True when the legend shares no pixel with the plot area.
    fn apart(&self) -> bool {
        let (a, b) = (&self.plot, &self.legend);
        let overlap = |p: &std::ops::Range<i32>, q: &std::ops::Range<i32>| {
            !p.is_empty() && !q.is_empty() && p.start < q.end && q.start < p.end
        };
        !(overlap(&a.0, &b.0) && overlap(&a.1, &b.1))
    }
}

/// An x–y chart of `series` over [xs] × [ys] with a legend column on its right: a line chart
/// (`S` = [`Series`]) or a labelled scatter plot (`S` = [`Labelled`]).
struct XyFigure<'a, S> {
    labels: &'a Labels,
    series: &'a [S],
    xs: (f64, f64),
    ys: (f64, f64),
}

impl<'a, S> XyFigure<'a, S> {
    fn over(labels: &'a Labels, series: &'a [S], xs: (f64, f64), ys: (f64, f64)) -> Self {
        XyFigure {
            labels,
            series,
            xs,
            ys,
        }
    }

    /// Fills `root` white, splits off the legend column for `entries`, draws the axes, the
    /// data by `plot`, then the legend.
    fn draw_with<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        entries: &[Entry],
        plot: impl FnOnce(&mut XyChart<'_, DB>) -> DrawResult,
    ) -> AreasResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (area, legend_area) = with_legend_column(root, entries);
        let mut chart = xy_chart(&area, self.labels, self.xs, self.ys)?;
        plot(&mut chart)?;
        legend::draw(&legend_area, entries)?;
        Ok(Areas {
            plot: chart.plotting_area().get_pixel_range(),
            legend: legend_area.get_pixel_range(),
        })
    }
}

impl XyFigure<'_, Series> {
    fn entries(&self) -> Vec<Entry> {
        let colours = PALETTE.iter().cycle();
        let entry = |(s, c): (&Series, &RGBColor)| Entry {
            label: s.label.clone(),
            sample: if s.markers_only {
                Sample::Marker(*c)
            } else {
                Sample::Line(*c, 2)
            },
        };
        self.series.iter().zip(colours).map(entry).collect()
    }
}

impl Legended for XyFigure<'_, Series> {
    fn draw_areas<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> AreasResult
    where
        DB::ErrorType: 'static,
    {
        self.draw_with(root, &self.entries(), |chart| {
            for (k, s) in self.series.iter().enumerate() {
                let colour = PALETTE[k % PALETTE.len()];
                if !s.markers_only {
                    chart.draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        colour.stroke_width(2),
                    ))?;
                }
                chart.draw_series(s.points.iter().map(|p| Circle::new(*p, 4, colour.filled())))?;
                if let Some(err) = &s.errors {
                    chart.draw_series(s.points.iter().zip(err).map(|(p, e)| {
                        ErrorBar::new_vertical(
                            p.0,
                            p.1 - e,
                            p.1,
                            p.1 + e,
                            colour.stroke_width(1),
                            8,
                        )
                    }))?;
                }
            }
            Ok(())
        })
    }
}

/// A scatter plot of labelled points (e.g. CPU cost against force error).
pub fn scatter(stem: &Path, labels: &Labels, series: &[Labelled]) -> anyhow::Result<Vec<PathBuf>> {
    let xs = range(series.iter().flat_map(|s| s.1.iter().map(|p| p.0)));
    let ys = range(series.iter().flat_map(|s| s.1.iter().map(|p| p.1)));
    // room on the right and at the top for the points' labels
    let xs = (xs.0, xs.1 + 0.15 * (xs.1 - xs.0));
    let ys = (ys.0, ys.1 + 0.05 * (ys.1 - ys.0));
    render(stem, &XyFigure::over(labels, series, xs, ys))
}

/// Labelled points of one scatter series: (x, y, label).
type Labelled = (String, Vec<(f64, f64, String)>);

impl Legended for XyFigure<'_, Labelled> {
    fn draw_areas<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> AreasResult
    where
        DB::ErrorType: 'static,
    {
        let entries: Vec<Entry> = self
            .series
            .iter()
            .zip(PALETTE.iter().cycle())
            .map(|((name, _), c)| Entry {
                label: name.clone(),
                sample: Sample::Marker(*c),
            })
            .collect();
        self.draw_with(root, &entries, |chart| {
            for (k, (_, pts)) in self.series.iter().enumerate() {
                let colour = PALETTE[k % PALETTE.len()];
                chart.draw_series(
                    pts.iter()
                        .map(|p| Circle::new((p.0, p.1), 5, colour.filled())),
                )?;
                // labels beside their markers (8 px right, 16 px up), not on them
                chart.draw_series(pts.iter().map(|p| {
                    EmptyElement::at((p.0, p.1))
                        + Text::new(p.2.clone(), (8, -16), (FONT, 13).into_font().color(&colour))
                }))?;
            }
            Ok(())
        })
    }
}

/// The node rectangle of (ix, iy).
fn cell(grid: &Grid, ix: usize, iy: usize) -> [(f64, f64); 2] {
    let (x, y, h) = (grid.x(ix), grid.y(iy), 0.5 * grid.h);
    [(x - h, y - h), (x + h, y + h)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_lies_outside_the_plot_area() {
        ensure_font();
        let series: Vec<Series> = ["ESPM (this crate)", "DEM"]
            .iter()
            .map(|name| Series {
                label: name.to_string(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                errors: None,
                markers_only: false,
            })
            .collect();
        let labels = Labels {
            title: "t".into(),
            x: "x".into(),
            y: "y".into(),
        };
        let fig = XyFigure::over(&labels, &series, (0.0, 1.0), (0.0, 2.0));
        let mut buf = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        let areas = fig.draw_areas(&root).unwrap();
        assert!(!areas.legend.0.is_empty() && !areas.plot.0.is_empty());
        assert!(areas.apart(), "{areas:?}");
        let crossed = Areas {
            plot: (0..10, 0..10),
            legend: (5..20, 9..12),
        };
        assert!(!crossed.apart());
        assert!(areas.legend.0.end - areas.legend.0.start >= legend::widest(&fig.entries()) as i32);
    }

    #[test]
    fn line_chart_writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let s = Series {
            label: "ESPM".into(),
            points: vec![(1.0, -2.0), (2.0, -3.5), (5.0, -4.0)],
            errors: Some(vec![0.1, 0.3, 0.2]),
            markers_only: false,
        };
        let l = Labels {
            title: "t".into(),
            x: "v_c".into(),
            y: "F_x".into(),
        };
        let out = lines(&dir.path().join("sweep"), &l, &[s]).unwrap();
        let png = std::fs::read(&out[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(&out[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("F_x"));
    }
}
