//! Tornado charts: per knob of the method, the relative change of a result (in %) at each of
//! the knob's other settings; one panel per result (F_x, F_y), stacked, with the knobs in the
//! same order in every panel (largest change over all panels at the top). A knob's settings
//! are bars side by side in its row (offset, never overlapping), each in its own colour and
//! labelled with its setting and value, so that neither colour nor a legend is needed to read
//! them. A setting whose run failed has no bar and says so. The axis spans at most ±100 %
//! (`CAP`): one setting that changes the result many-fold (spar 0.9 on a small run moved F_y
//! by +15000 %) would otherwise flatten every other bar to a line; a bar beyond the cap is cut
//! at the axis' end and its label gives its value and says it is cut.

use super::{DrawResult, FONT, Figure, PALETTE, range, render_at};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One knob: its name and the change of the result at each setting (`None`: the run failed).
#[derive(Debug, Clone, PartialEq)]
pub struct Knob {
    pub name: String,
    pub settings: Vec<(String, Option<f64>)>,
}

/// One panel: a result's changes, knob by knob; `x` is the axis label with its unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x: String,
    pub knobs: Vec<Knob>,
}

/// Colours of a knob's first, second, … setting.
const SETTING_COLOURS: [RGBColor; 3] = [PALETTE[0], PALETTE[4], PALETTE[2]];
/// Height of one panel (px) and the canvas width.
const PANEL: u32 = 380;
const WIDTH: u32 = 1000;
const CAPTION: u32 = 44;
/// The largest |change| (%) the axis spans.
const CAP: f64 = 100.0;

/// Writes `STEM.png` and `STEM.svg`: the panels stacked under `title`. Every panel must list
/// the same knobs in the same order.
pub fn tornado(stem: &Path, title: &str, panels: &[Panel]) -> anyhow::Result<Vec<PathBuf>> {
    let names = |p: &Panel| p.knobs.iter().map(|k| k.name.clone()).collect::<Vec<_>>();
    anyhow::ensure!(
        panels.windows(2).all(|w| names(&w[0]) == names(&w[1])),
        "{}: the tornado's panels list different knobs",
        stem.display()
    );
    let size = (WIDTH, CAPTION + PANEL * panels.len().max(1) as u32);
    render_at(
        stem,
        size,
        &TornadoFigure {
            title,
            panels,
            order: order(panels),
        },
    )
}

/// The knobs' indices from the smallest largest-change (bottom row) to the largest (top).
fn order(panels: &[Panel]) -> Vec<usize> {
    let n = panels.first().map_or(0, |p| p.knobs.len());
    let width = |k: usize| {
        panels
            .iter()
            .flat_map(|p| p.knobs[k].settings.iter().filter_map(|s| s.1))
            .fold(0.0, |m: f64, v| m.max(v.abs()))
    };
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| width(a).total_cmp(&width(b)));
    idx
}

/// One drawn bar: its row band [y0, y1] (data units; row r spans r ± 0.4), value (cut at
/// ±`CAP`), colour and text.
#[derive(Debug, Clone, PartialEq)]
struct Bar {
    y: (f64, f64),
    value: Option<f64>,
    colour: RGBColor,
    text: String,
}

/// The bars of a panel, its knobs placed in rows by `order`.
fn bars(panel: &Panel, order: &[usize]) -> Vec<Bar> {
    let mut out = Vec::new();
    for (row, &k) in order.iter().enumerate() {
        let settings = &panel.knobs[k].settings;
        let band = 0.8 / settings.len().max(1) as f64;
        for (j, (setting, value)) in settings.iter().enumerate() {
            // the first setting on top
            let top = row as f64 + 0.4 - j as f64 * band;
            out.push(Bar {
                y: (top - 0.92 * band, top),
                value: value.map(|v| v.clamp(-CAP, CAP)),
                colour: SETTING_COLOURS[j % SETTING_COLOURS.len()],
                text: match value {
                    Some(v) if v.abs() > CAP => format!("{setting}: {v:+.1}% (bar cut)"),
                    Some(v) => format!("{setting}: {v:+.1}%"),
                    None => format!("{setting}: run failed"),
                },
            });
        }
    }
    out
}

struct TornadoFigure<'a> {
    title: &'a str,
    panels: &'a [Panel],
    order: Vec<usize>,
}

impl Figure for TornadoFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let (head, body) = root.split_vertically(CAPTION);
        head.titled(self.title, (FONT, 24))?;
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(&areas) {
            self.draw_panel(area, panel)?;
        }
        Ok(())
    }
}

impl TornadoFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let bars = bars(panel, &self.order);
        let (lo, hi) = range(bars.iter().filter_map(|b| b.value).chain([0.0]));
        // room either side for the bars' labels
        let room = 0.45 * (hi - lo);
        let n = self.order.len().max(1) as f64;
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(170)
            .build_cartesian_2d(lo - room..hi + room, -0.5..n - 0.5)?;
        let names: Vec<String> = self
            .order
            .iter()
            .map(|&k| panel.knobs[k].name.clone())
            .collect();
        chart
            .configure_mesh()
            .x_desc(&panel.x)
            .y_labels(names.len())
            .y_label_formatter(&|y| {
                let k = y.round();
                if (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() {
                    names[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 17))
            .disable_y_mesh()
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for b in &bars {
            let v = b.value.unwrap_or(0.0);
            if b.value.is_some() {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, b.y.0), (v, b.y.1)],
                    b.colour.filled(),
                )))?;
            }
            // the label just past the bar's end, on the side it points to
            let (dx, anchor) = if v < 0.0 {
                (-6, plotters::style::text_anchor::HPos::Right)
            } else {
                (6, plotters::style::text_anchor::HPos::Left)
            };
            let style =
                (FONT, 14)
                    .into_font()
                    .color(&BLACK)
                    .pos(plotters::style::text_anchor::Pos::new(
                        anchor,
                        plotters::style::text_anchor::VPos::Center,
                    ));
            chart.draw_series(std::iter::once(
                EmptyElement::at((v, 0.5 * (b.y.0 + b.y.1)))
                    + Text::new(b.text.clone(), (dx, 0), style),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            [(0.0, -0.5), (0.0, n - 0.5)],
            BLACK.stroke_width(1),
        ))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A knob's name and its (setting, change) pairs.
    type Changes<'a> = (&'a str, &'a [(&'a str, Option<f64>)]);

    fn panel(title: &str, changes: &[Changes]) -> Panel {
        Panel {
            title: title.into(),
            x: "change (%)".into(),
            knobs: changes
                .iter()
                .map(|(name, s)| Knob {
                    name: name.to_string(),
                    settings: s.iter().map(|(a, v)| (a.to_string(), *v)).collect(),
                })
                .collect(),
        }
    }

    fn two() -> [Panel; 2] {
        let beta = [("0.02", Some(-20.0)), ("0.1", Some(15.0))];
        let grid = [("1.0", Some(3.0))];
        let spar = [("0.9", Some(2125.0))];
        let beta_y = [("0.02", Some(1.0)), ("0.1", None)];
        let grid_y = [("1.0", Some(-40.0))];
        let spar_y = [("0.9", Some(-5.0))];
        [
            panel("F_x", &[("beta", &beta), ("grid", &grid), ("spar", &spar)]),
            panel(
                "F_y",
                &[("beta", &beta_y), ("grid", &grid_y), ("spar", &spar_y)],
            ),
        ]
    }

    #[test]
    fn a_knobs_settings_are_offset_and_coloured_apart() {
        let p = two();
        // spar's 2125 % in F_x puts it on top, then the grid's −40 % in F_y, in both panels
        let order = order(&p);
        assert_eq!(order, vec![0, 1, 2]);
        let b = bars(&p[0], &order);
        assert_eq!(b.len(), 4);
        assert_eq!(b[3].value, Some(CAP));
        assert_eq!(b[3].text, "0.9: +2125.0% (bar cut)");
        let (first, second) = (&b[0], &b[1]);
        assert!(first.y.0 > second.y.1, "{first:?} {second:?}");
        assert_ne!(first.colour, second.colour);
        assert!(
            b.iter()
                .all(|x| x.y.0 >= -0.5 && x.y.1 <= order.len() as f64 - 0.5)
        );
        assert_eq!(bars(&p[1], &order)[1].text, "0.1: run failed");
    }

    #[test]
    fn both_panels_are_drawn_and_mismatched_knobs_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = two();
        let out = tornado(&dir.path().join("t"), "Sensitivity", &p).unwrap();
        let svg = std::fs::read_to_string(&out[1]).unwrap();
        for text in ["F_x", "F_y", "0.02: -20.0%", "1.0: -40.0%", "run failed"] {
            assert!(svg.contains(text), "{text}");
        }
        let mut bad = p.clone();
        bad[1].knobs.pop();
        assert!(tornado(&dir.path().join("u"), "S", &bad).is_err());
    }
}
