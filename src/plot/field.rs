//! Maps of a grid field (Figs. 5, 6, 13, 14, 16): valid nodes coloured, masked nodes grey, the
//! plough's face drawn, optionally the yield boundary X_b(Y) and the free surface.

use super::{DrawResult, FONT, Figure, Labels, cell, render};
use crate::grid::Grid;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::{Path, PathBuf};

/// What a field map shows.
#[derive(Debug, Clone)]
pub struct FieldMap<'a> {
    pub grid: &'a Grid,
    pub values: &'a [f64],
    pub valid: &'a [bool],
    /// Title, X and Y axis labels (with units), and the colour bar's label in `labels.title`'s
    /// companion `bar`.
    pub labels: Labels,
    pub bar: String,
    /// The plough face: its angle α in degrees and the height of the blade's top.
    pub plough: Option<(f64, f64)>,
    /// Points of a line to draw over the field (the yield boundary, the free surface).
    pub overlays: Vec<(String, Vec<(f64, f64)>)>,
}

/// Writes `STEM.png` and `STEM.svg` of a field map.
pub fn field_map(stem: &Path, map: &FieldMap) -> anyhow::Result<Vec<PathBuf>> {
    anyhow::ensure!(
        map.values.len() == map.grid.len() && map.valid.len() == map.grid.len(),
        "{}: field and grid sizes differ",
        stem.display()
    );
    render(stem, map)
}

/// Colour scale: viridis for a field of one sign, blue–white–red symmetric about 0 otherwise.
#[derive(Debug, Clone, Copy)]
struct Scale {
    lo: f64,
    hi: f64,
    diverging: bool,
}

impl Scale {
    fn of(values: &[f64], valid: &[bool]) -> Scale {
        let (lo, hi) = values
            .iter()
            .zip(valid)
            .filter(|(v, ok)| **ok && v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (v, _)| {
                (a.min(*v), b.max(*v))
            });
        if !lo.is_finite() {
            return Scale {
                lo: 0.0,
                hi: 1.0,
                diverging: false,
            };
        }
        if lo < 0.0 && hi > 0.0 {
            let m = lo.abs().max(hi);
            Scale {
                lo: -m,
                hi: m,
                diverging: true,
            }
        } else if hi > lo {
            Scale {
                lo,
                hi,
                diverging: false,
            }
        } else {
            Scale {
                lo: lo - 0.5,
                hi: hi + 0.5,
                diverging: false,
            }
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

impl Figure for FieldMap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let g = self.grid;
        let scale = Scale::of(self.values, self.valid);
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 - 130);
        let (x0, x1) = (g.x(0) - 0.5 * g.h, g.x(g.nx.saturating_sub(1)) + 0.5 * g.h);
        let (y0, y1) = (g.y(0) - 0.5 * g.h, g.y(g.ny.saturating_sub(1)) + 0.5 * g.h);
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.labels.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.labels.x)
            .y_desc(&self.labels.y)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()?;
        let grey = RGBColor(215, 215, 215);
        chart.draw_series((0..g.len()).map(|k| {
            let (ix, iy) = g.coords(k);
            let c = if self.valid[k] && self.values[k].is_finite() {
                scale.colour(self.values[k])
            } else {
                grey
            };
            Rectangle::new(cell(g, ix, iy), c.filled())
        }))?;
        if let Some((alpha, top)) = self.plough {
            let cot = 1.0 / alpha.to_radians().tan();
            chart
                .draw_series(LineSeries::new(
                    [(0.0, 0.0), (-top * cot, top)],
                    BLACK.stroke_width(4),
                ))?
                .label("plough")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(4)));
        }
        for (k, (name, pts)) in self.overlays.iter().enumerate() {
            let colour = [RED, MAGENTA, CYAN][k % 3];
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        if self.plough.is_some() || !self.overlays.is_empty() {
            chart
                .configure_series_labels()
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
        }
        self.draw_bar(&bar, scale)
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
            .margin_top(50)
            .margin_bottom(55)
            .margin_right(10)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)?;
        bar.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(&self.bar)
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15))
            .draw()?;
        let steps = 100;
        let dv = (scale.hi - scale.lo) / steps as f64;
        bar.draw_series((0..steps).map(|k| {
            let v = scale.lo + k as f64 * dv;
            Rectangle::new(
                [(0.0, v), (1.0, v + dv)],
                scale.colour(v + 0.5 * dv).filled(),
            )
        }))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_with_a_masked_hole_and_the_plough_is_drawn() {
        let grid = Grid {
            h: 0.5,
            i0: -4,
            j0: 0,
            nx: 20,
            ny: 10,
        };
        let values: Vec<f64> = (0..grid.len()).map(|k| (k as f64 * 0.1).sin()).collect();
        let valid: Vec<bool> = (0..grid.len()).map(|k| k % 7 != 0).collect();
        let dir = tempfile::tempdir().unwrap();
        let map = FieldMap {
            grid: &grid,
            values: &values,
            valid: &valid,
            labels: Labels {
                title: "D_xx".into(),
                x: "X".into(),
                y: "Y".into(),
            },
            bar: "D_xx (1/time)".into(),
            plough: Some((50.0, 4.0)),
            overlays: vec![("yield boundary".into(), vec![(3.0, 0.0), (4.0, 2.0)])],
        };
        let out = field_map(&dir.path().join("dxx"), &map).unwrap();
        assert!(std::fs::metadata(&out[0]).unwrap().len() > 1000);
        assert!(
            std::fs::read_to_string(&out[1])
                .unwrap()
                .contains("yield boundary")
        );
        assert!(Scale::of(&values, &valid).diverging);
    }
}
