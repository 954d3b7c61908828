//! The report of a training run: its curves (`curves.svg`), the summary table and the
//! configuration it was started with. The training crate decides which curves a task has.

use std::path::{Path, PathBuf};

use scenes::Result;

use crate::html::{Page, write_report};
use crate::plot::{Plot, figure_svg};

/// The curves file of a run folder and of its report.
pub const CURVES_FILE: &str = "curves.svg";

/// What a run's page shows.
#[derive(Debug, Clone, Default)]
pub struct RunPage {
    pub title: String,
    /// Sentences above the curves (what the run trained, where its weights are).
    pub notes: Vec<String>,
    pub curves: Vec<Plot>,
    pub summary_header: Vec<String>,
    pub summary_rows: Vec<Vec<String>>,
    /// The run's `config.json`, shown as it is.
    pub config: String,
}

/// `curves` as the SVG of [`CURVES_FILE`], two panels a row.
pub fn curves_svg(curves: &[Plot]) -> Result<String> {
    figure_svg(curves, 2)
}

/// Writes the run's report folder `out`: `curves.svg` and `index.html`.
pub fn write_run_report(out: &Path, run: &RunPage) -> Result<PathBuf> {
    let mut page = Page::new(&run.title);
    for note in &run.notes {
        page.paragraph(note);
    }
    page.heading(2, "Curves");
    page.figure(CURVES_FILE, "Per epoch; grey lines mark schedule changes.");
    page.heading(2, "Epochs");
    let header: Vec<&str> = run.summary_header.iter().map(String::as_str).collect();
    page.table(&header, &run.summary_rows);
    page.heading(2, "Configuration");
    page.preformatted(&run.config);
    write_report(
        out,
        &page,
        &[(
            CURVES_FILE.to_string(),
            curves_svg(&run.curves)?.into_bytes(),
        )],
    )
}
