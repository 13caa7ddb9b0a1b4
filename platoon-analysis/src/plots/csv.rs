//! The CSV beside a figure: exactly what it draws (the samples inside the window, the
//! vehicles drawn), plain RFC 4180 with a header row and no comment lines, NaN as an empty
//! cell; and `events.csv`, the event lines.

use std::path::Path;

use super::backend::write_atomically;
use super::panel::Curve;
use super::series::Marker;
use super::PlotError;

/// A table of numbers with a header row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

/// A number as a cell: empty for NaN, the shortest text that reads back the same otherwise.
fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x}")
    }
}

/// A text cell, quoted when it needs to be.
fn text_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Table {
    /// `t_s` and one column per `columns`, the rows of the samples at times inside `window`.
    pub fn of_time(t: &[f64], window: [f64; 2], columns: &[(String, &[f64])]) -> Table {
        let mut header = vec!["t_s".to_string()];
        header.extend(columns.iter().map(|(n, _)| n.clone()));
        let rows = t
            .iter()
            .enumerate()
            .filter(|(_, t)| **t >= window[0] && **t <= window[1])
            .map(|(k, t)| {
                let mut row = vec![*t];
                row.extend(
                    columns
                        .iter()
                        .map(|(_, c)| c.get(k).copied().unwrap_or(f64::NAN)),
                );
                row
            })
            .collect();
        Table { header, rows }
    }

    /// The CSV text (lines end with CRLF, as RFC 4180 has them).
    pub fn text(&self) -> String {
        let mut out = self.header.join(",");
        out.push_str("\r\n");
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|x| cell(*x)).collect();
            out.push_str(&cells.join(","));
            out.push_str("\r\n");
        }
        out
    }
}

/// The columns of the curves of a figure's panels, each once (in the order drawn): the curve,
/// then its band.
pub(crate) fn columns_of<'a>(panels: &[&[Curve<'a>]]) -> Vec<(String, &'a [f64])> {
    let mut out: Vec<(String, &'a [f64])> = Vec::new();
    for curves in panels {
        for c in curves.iter() {
            let mut push = |name: &String, y: &'a [f64]| {
                if !out.iter().any(|(n, _)| n == name) {
                    out.push((name.clone(), y));
                }
            };
            push(&c.column, c.y);
            if let Some((band, name)) = &c.band {
                push(name, band);
            }
        }
    }
    out
}

/// `events.csv`: `t_s,kind,vehicle,label`, one row per event line inside `window`.
pub(crate) fn events_text(markers: &[Marker], window: [f64; 2]) -> String {
    let mut out = String::from("t_s,kind,vehicle,label\r\n");
    for m in markers
        .iter()
        .filter(|m| m.t >= window[0] && m.t <= window[1])
    {
        let vehicle = m.vehicle.map_or(String::new(), |v| v.to_string());
        out.push_str(&format!(
            "{},{},{vehicle},{}\r\n",
            cell(m.t),
            m.kind.name(),
            text_cell(&m.label)
        ));
    }
    out
}

/// Writes `text` as `path` (atomically).
pub(crate) fn write(path: &Path, text: &str) -> Result<(), PlotError> {
    write_atomically(path, text.as_bytes())
}
