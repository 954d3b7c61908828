//! pam-report: pictures of pam's outputs that a person looks at rather than reads. SVG plots
//! ([`plot`], drawn with `plotters`) and self-contained HTML folders ([`html`]: `index.html`
//! with its SVGs and thumbnails, no server, no network, no JavaScript framework) for a dataset
//! ([`dataset`]), a training run ([`run`]) and an evaluation ([`eval`]).
//!
//! Not for: computing metrics or reading a run's or a results file's own formats. The
//! training and inference crates compute their numbers and hand them over as plots and
//! tables; only the dataset report reads its input itself (a BOP split, through `scenes`).

pub mod dataset;
pub mod eval;
pub mod html;
pub mod plot;
pub mod run;
pub mod thumbs;

pub use html::{Page, escape, write_report};
pub use plot::{Bars, Histogram, LineChart, Marker, Plot, Series, figure_svg};
