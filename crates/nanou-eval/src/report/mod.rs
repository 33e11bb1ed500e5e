//! Markdown + self-contained HTML reports with tables, charts and the qualitative grid.

pub mod figures;
pub mod html;
pub mod input;
pub mod markdown;
pub mod tables;

use std::path::{Path, PathBuf};

pub use input::{AgreementEntry, CurvesSource, ModelRow, ReportInput, row_labels};

use crate::error::{EvalError, Result};

/// The files `write_report` produced.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportFiles {
    /// `report.md` (links the PNGs beside it).
    pub markdown: PathBuf,
    /// `report.html` (self-contained).
    pub html: PathBuf,
    /// Every PNG written beside them.
    pub pictures: Vec<PathBuf>,
}

/// Writes `report.md`, `report.html` and the PNG figures into `out_dir` (created if missing).
pub fn write_report(input: &ReportInput, out_dir: &Path) -> Result<ReportFiles> {
    if input.rows.is_empty() {
        return Err(EvalError::Report("no model rows: nothing to report".into()));
    }
    std::fs::create_dir_all(out_dir).map_err(|source| EvalError::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let figures = figures::render_figures(input)?;
    let mut pictures = Vec::new();
    for f in &figures {
        let path = out_dir.join(&f.file);
        write(&path, &f.image.png)?;
        pictures.push(path);
    }
    let markdown = out_dir.join("report.md");
    write(
        &markdown,
        markdown::render_markdown(input, &figures).as_bytes(),
    )?;
    let html = out_dir.join("report.html");
    write(&html, html::render_html(input, &figures).as_bytes())?;
    Ok(ReportFiles {
        markdown,
        html,
        pictures,
    })
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(nanou_io::write_atomic(path, bytes)?)
}
