//! Training curves: read from the trainer's metrics CSV or given in memory, drawn as PNG.

use std::path::Path;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};
use crate::font::plot_text_available;
use crate::plot::canvas::{LegendEntry, PlotImage, render, series_colour};

/// One named line of (x, y) points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Column name, e.g. `val_loss`.
    pub name: String,
    /// Points in x order.
    pub points: Vec<(f64, f64)>,
}

/// The curves of one training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingCurves {
    /// Run label shown in the report, e.g. `student (QAD)`.
    pub title: String,
    /// Name of the x axis (the CSV's first column, usually `epoch`).
    pub x_label: String,
    /// Every numeric column after the first.
    pub series: Vec<Series>,
}

impl TrainingCurves {
    /// Reads a CSV with a header row; the first column is x, every other column with numbers
    /// becomes a series (empty, `nan` and `inf` cells are gaps). Columns without a single number
    /// (timestamps, phase names) are dropped; a stray word in a numeric column is an error.
    pub fn from_csv(path: &Path, title: &str) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| EvalError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse_csv(&text, title).map_err(|(line, reason)| EvalError::Csv {
            path: path.to_owned(),
            line,
            reason,
        })
    }

    /// [`TrainingCurves::from_csv`] on text already in memory; errors carry (line, reason).
    pub fn parse_csv(text: &str, title: &str) -> std::result::Result<Self, (usize, String)> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines
            .next()
            .ok_or((1, "file is empty, expected a header row".to_owned()))?;
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        if names.len() < 2 {
            return Err((1, format!("header {header:?} has fewer than two columns")));
        }
        let mut cells: Vec<Vec<(usize, Option<f64>, bool)>> = vec![Vec::new(); names.len()];
        let mut xs = Vec::new();
        for (i, line) in lines {
            let row: Vec<&str> = line.split(',').map(str::trim).collect();
            if row.len() != names.len() {
                return Err((
                    i + 1,
                    format!("{} cells, header has {}", row.len(), names.len()),
                ));
            }
            let x: f64 = row[0]
                .parse()
                .map_err(|_| (i + 1, format!("{}: {:?} is not a number", names[0], row[0])))?;
            xs.push(x);
            for (c, cell) in row.iter().enumerate().skip(1) {
                let v = cell.parse::<f64>().ok();
                cells[c].push((
                    i + 1,
                    v.filter(|v| v.is_finite()),
                    v.is_none() && !cell.is_empty(),
                ));
            }
        }
        let mut series = Vec::new();
        for (c, col) in cells.iter().enumerate().skip(1) {
            if col.iter().all(|(_, v, _)| v.is_none()) {
                continue; // a text column
            }
            if let Some((line, _, _)) = col.iter().find(|(_, _, word)| *word) {
                return Err((*line, format!("column {} holds a non-number", names[c])));
            }
            let points = col
                .iter()
                .zip(&xs)
                .filter_map(|((_, v, _), &x)| v.map(|y| (x, y)))
                .collect();
            series.push(Series {
                name: names[c].to_owned(),
                points,
            });
        }
        Ok(Self {
            title: title.to_owned(),
            x_label: names[0].to_owned(),
            series,
        })
    }
}

/// The panel a series is drawn in: each has its own y axis, so that epoch seconds (tens) do
/// not squash a metric in [0, 1] into the bottom of a shared one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Panel {
    Loss,
    Metric,
    Time,
}

impl Panel {
    /// The panel of a column, `None` for the learning rate (left out: on any shared scale it
    /// would flatten the other lines, and the report states the schedule).
    fn of(name: &str) -> Option<Self> {
        let n = name.to_ascii_lowercase();
        if n == "lr" || n.contains("learning_rate") {
            None
        } else if n.contains("loss") {
            Some(Panel::Loss)
        } else if n.contains("second") || n.contains("time") {
            Some(Panel::Time)
        } else {
            Some(Panel::Metric)
        }
    }

    fn y_label(self) -> &'static str {
        match self {
            Panel::Loss => "loss",
            Panel::Metric => "metric",
            Panel::Time => "seconds",
        }
    }

    /// Losses fall and metrics rise: each legend goes where its lines are not.
    fn legend_corner(self) -> SeriesLabelPosition {
        match self {
            Panel::Metric => SeriesLabelPosition::LowerRight,
            Panel::Loss | Panel::Time => SeriesLabelPosition::UpperRight,
        }
    }
}

/// Draws losses, metrics and epoch times side by side against the x column.
pub fn training_curves_png(curves: &TrainingCurves) -> Result<PlotImage> {
    draw_curves(curves, plot_text_available())
}

pub(crate) fn draw_curves(curves: &TrainingCurves, text: bool) -> Result<PlotImage> {
    let drawn: Vec<(usize, &Series, Panel)> = curves
        .series
        .iter()
        .filter(|s| !s.points.is_empty())
        .filter_map(|s| Panel::of(&s.name).map(|p| (s, p)))
        .enumerate()
        .map(|(i, (s, p))| (i, s, p))
        .collect();
    if drawn.is_empty() {
        return Err(EvalError::Report(format!(
            "training curves {:?} have no numeric series",
            curves.title
        )));
    }
    let panels: Vec<(Panel, Vec<(usize, &Series)>)> = [Panel::Loss, Panel::Metric, Panel::Time]
        .into_iter()
        .map(|panel| {
            let lines = drawn.iter().filter(|d| d.2 == panel).map(|&(i, s, _)| (i, s)).collect::<Vec<_>>();
            (panel, lines)
        })
        .filter(|(_, lines)| !lines.is_empty())
        .collect();
    let (width, height) = (520 * panels.len() as u32, 360);
    let png = render("training curves", width, height, |root| {
        let areas = root.split_evenly((1, panels.len()));
        for (area, (panel, lines)) in areas.iter().zip(&panels) {
            draw_panel(area, lines, &curves.x_label, panel.y_label(), panel.legend_corner(), text)?;
        }
        Ok(())
    })?;
    let legend = drawn
        .iter()
        .map(|(i, s, _)| {
            let c = series_colour(*i);
            LegendEntry {
                label: s.name.clone(),
                rgb: [c.0, c.1, c.2],
            }
        })
        .collect();
    Ok(PlotImage {
        png,
        width,
        height,
        legend,
        has_text: text,
    })
}

fn draw_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &[(usize, &Series)],
    x_label: &str,
    y_label: &str,
    corner: SeriesLabelPosition,
    text: bool,
) -> std::result::Result<(), String> {
    let pts = || panel.iter().flat_map(|(_, s)| s.points.iter().copied());
    let (x0, x1) = span(pts().map(|p| p.0));
    let (y0, y1) = span(pts().map(|p| p.1));
    let mut builder = ChartBuilder::on(area);
    builder.margin(12);
    if text {
        builder.x_label_area_size(36).y_label_area_size(56);
    }
    let mut chart = builder
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let mut mesh = chart.configure_mesh();
    mesh.light_line_style(RGBColor(244, 244, 244))
        .max_light_lines(2);
    if text {
        mesh.x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14));
    } else {
        // Grid lines at the usual tick positions; with no label area no text is drawn.
        mesh.x_labels(11).y_labels(11).disable_axes();
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (i, s) in panel {
        let colour = series_colour(*i);
        let series = chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                colour.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
        if text {
            series.label(s.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Range of `values` padded by 5 %, never empty (plotters needs x0 < x1).
pub(crate) fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CSV: &str = "epoch,train_loss,val_loss,val_miou,lr,phase\n0,0.9,1.0,0.4,0.001,warm\n1,0.6,0.7,,0.001,main\n2,0.5,0.65,0.7,0.0002,main\n";

    #[test]
    fn csv_columns_become_series_with_gaps() {
        let c = TrainingCurves::parse_csv(CSV, "run").unwrap();
        assert_eq!(c.x_label, "epoch");
        let names: Vec<&str> = c.series.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["train_loss", "val_loss", "val_miou", "lr"]);
        assert_eq!(c.series[2].points, [(0.0, 0.4), (2.0, 0.7)]);
    }

    #[test]
    fn csv_errors_name_the_line() {
        let e = TrainingCurves::parse_csv("epoch,loss\n0,0.5\n1,abc\n2,0.3\n", "r").unwrap_err();
        assert_eq!(e.0, 3, "{e:?}");
        let e = TrainingCurves::parse_csv("epoch,loss\n0,0.5,9\n", "r").unwrap_err();
        assert_eq!(e.0, 2);
        assert!(TrainingCurves::parse_csv("", "r").is_err());
        let e = TrainingCurves::from_csv(Path::new("/nonexistent/curves.csv"), "r").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/curves.csv"));
    }

    #[test]
    fn epoch_seconds_get_their_own_panel() {
        assert_eq!(Panel::of("val_miou"), Some(Panel::Metric));
        assert_eq!(Panel::of("val_loss"), Some(Panel::Loss));
        assert_eq!(Panel::of("seconds"), Some(Panel::Time));
        assert_eq!(Panel::of("lr"), None);
        // The trainer's own columns: loss, metric and time panels, three plots wide.
        let trainer = "epoch,train_loss,val_loss,val_miou,lr,seconds\n0,0.5,0.6,0.4,1e-3,31.5\n1,0.4,0.5,0.6,1e-3,30.9\n";
        let c = TrainingCurves::parse_csv(trainer, "run").unwrap();
        let img = draw_curves(&c, false).unwrap();
        assert_eq!((img.width, img.legend.len()), (3 * 520, 4));
    }

    #[test]
    fn curves_render_with_and_without_text() {
        let c = TrainingCurves::parse_csv(CSV, "run").unwrap();
        for text in [false, plot_text_available()] {
            let img = draw_curves(&c, text).unwrap();
            assert_eq!((img.width, img.height), (1040, 360));
            // lr is left out of the picture.
            assert_eq!(img.legend.len(), 3);
            let decoded = image::load_from_memory(&img.png).unwrap().to_rgb8();
            // Something other than the white background was drawn.
            assert!(decoded.pixels().any(|p| p.0 != [255, 255, 255]));
        }
    }
}
