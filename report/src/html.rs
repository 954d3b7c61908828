//! A self-contained HTML page: headings, paragraphs, tables, figures and image grids with the
//! style sheet inline, so the folder opens from disk in any browser without a server or the
//! network. Every string is escaped where it enters the page; the only markup that does not
//! go through [`escape`] is this module's own.
//!
//! The page checks its images once it has loaded: a picture that did not load is outlined in
//! red and reported on the browser's console, and `<body data-broken-images="N">` counts
//! them, so a missing file is seen rather than left blank.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use scenes::{Error, Result};

/// `text` with `& < > " '` replaced by their entities: safe as element content and as a
/// quoted attribute value.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
figure { margin: 0.8em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
.grid { display: flex; flex-wrap: wrap; gap: 10px; }
.card { border: 1px solid #ddd; padding: 6px; font-size: 0.8em; width: 100%; max-width: 560px; }
.card img { width: 32%; margin-right: 1%; }
.card.wide img { width: 100%; }
.hidden { display: none; }
img.broken { outline: 3px solid #d00; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
.note { color: #555; font-size: 0.9em; }
";

const IMAGE_CHECK: &str = "
window.addEventListener('load', function () {
  var broken = 0;
  document.querySelectorAll('img').forEach(function (img) {
    if (!img.complete || img.naturalWidth === 0) {
      broken += 1;
      img.classList.add('broken');
      console.error('image failed to load: ' + img.getAttribute('src'));
    }
  });
  document.body.setAttribute('data-broken-images', String(broken));
});
";

/// The page being built.
#[derive(Debug, Clone, Default)]
pub struct Page {
    title: String,
    body: String,
    scripts: Vec<&'static str>,
}

/// One picture of a grid card: a file in the report folder and its alt text.
#[derive(Debug, Clone)]
pub struct Picture {
    pub src: String,
    pub alt: String,
}

/// A card of an image grid: pictures side by side, a caption, and the words a filter
/// matches (e.g. the object ids in the frame).
#[derive(Debug, Clone)]
pub struct Card {
    pub pictures: Vec<Picture>,
    pub caption: String,
    pub tags: Vec<String>,
}

impl Page {
    pub fn new(title: &str) -> Page {
        let mut page = Page {
            title: title.to_string(),
            ..Default::default()
        };
        page.heading(1, title);
        page
    }

    /// A heading of `level` 1 to 3.
    pub fn heading(&mut self, level: u8, text: &str) {
        let level = level.clamp(1, 3);
        let id = anchor(text);
        let _ = writeln!(
            self.body,
            "<h{level} id=\"{id}\">{}</h{level}>",
            escape(text)
        );
    }

    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
    }

    /// A paragraph in the smaller grey of side notes.
    pub fn note(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p class=\"note\">{}</p>", escape(text));
    }

    /// Preformatted text (a config file, a log).
    pub fn preformatted(&mut self, text: &str) {
        let _ = writeln!(self.body, "<pre>{}</pre>", escape(text));
    }

    /// A table with a header row.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        self.body.push_str("<table>\n<tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr>\n");
        for row in rows {
            self.body.push_str("<tr>");
            for cell in row {
                let _ = write!(self.body, "<td>{}</td>", escape(cell));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
    }

    /// A list of links (`href` relative to the page) with a description each.
    pub fn links(&mut self, items: &[(String, String, String)]) {
        self.body.push_str("<ul>\n");
        for (href, label, description) in items {
            let _ = writeln!(
                self.body,
                "<li><a href=\"{}\">{}</a>: {}</li>",
                escape(href),
                escape(label),
                escape(description)
            );
        }
        self.body.push_str("</ul>\n");
    }

    /// An image (a file in the report folder) with a caption.
    pub fn figure(&mut self, src: &str, caption: &str) {
        let _ = writeln!(
            self.body,
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            escape(src),
            escape(caption),
            escape(caption)
        );
    }

    /// A grid of cards; with `filter` a drop-down above it shows only the cards tagged with
    /// the chosen word (its options: `filter`'s `(tag, label)` pairs).
    pub fn grid(&mut self, cards: &[Card], filter: Option<&[(String, String)]>, wide: bool) {
        if let Some(options) = filter {
            self.body.push_str(
                "<p><label>Show frames with <select class=\"grid-filter\">\
                 <option value=\"\">every object</option>",
            );
            for (tag, label) in options {
                let _ = write!(
                    self.body,
                    "<option value=\"{}\">{}</option>",
                    escape(tag),
                    escape(label)
                );
            }
            self.body.push_str("</select></label></p>\n");
            if !self.scripts.contains(&GRID_FILTER) {
                self.scripts.push(GRID_FILTER);
            }
        }
        self.body.push_str("<div class=\"grid\">\n");
        for card in cards {
            let tags: Vec<String> = card.tags.iter().map(|t| escape(t)).collect();
            let _ = write!(
                self.body,
                "<div class=\"card{}\" data-tags=\" {} \">",
                if wide { " wide" } else { "" },
                tags.join(" ")
            );
            for p in &card.pictures {
                let _ = write!(
                    self.body,
                    "<img src=\"{}\" alt=\"{}\" loading=\"lazy\">",
                    escape(&p.src),
                    escape(&p.alt)
                );
            }
            let _ = writeln!(self.body, "<div>{}</div></div>", escape(&card.caption));
        }
        self.body.push_str("</div>\n");
    }

    /// The whole document.
    pub fn render(&self) -> String {
        let mut html = format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
             <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
            escape(&self.title)
        );
        html.push_str(&self.body);
        for script in self.scripts.iter().chain(std::iter::once(&IMAGE_CHECK)) {
            let _ = writeln!(html, "<script>{script}</script>");
        }
        html.push_str("</body>\n</html>\n");
        html
    }
}

const GRID_FILTER: &str = "
document.querySelectorAll('select.grid-filter').forEach(function (select) {
  select.addEventListener('change', function () {
    var grid = select.closest('p').nextElementSibling;
    grid.querySelectorAll('.card').forEach(function (card) {
      var show = select.value === '' || card.dataset.tags.indexOf(' ' + select.value + ' ') >= 0;
      card.classList.toggle('hidden', !show);
    });
  });
});
";

/// An id for a heading: lower-case letters and digits, the rest as `-`.
fn anchor(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect()
}

/// Writes a report folder: every `(name, bytes)` file, then `index.html` from `page` last, so
/// a page never names a file that is not there yet. Each file is written atomically; `names`
/// may hold one `/` (a subfolder such as `thumbs/`). Returns the page's path.
pub fn write_report(dir: &Path, page: &Page, files: &[(String, Vec<u8>)]) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    for (name, bytes) in files {
        if name.is_empty() || name.starts_with('/') || name.split('/').any(|p| p == "..") {
            return Err(Error::Invalid(format!(
                "report file name {name:?}: expected a relative name inside the report folder"
            )));
        }
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        scenes::io::write_atomic(&path, bytes)?;
    }
    let index = dir.join("index.html");
    scenes::io::write_atomic(&index, page.render().as_bytes())?;
    Ok(index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_and_quotes() {
        assert_eq!(
            escape(r#"<img src="x" onerror='a()'>&"#),
            "&lt;img src=&quot;x&quot; onerror=&#39;a()&#39;&gt;&amp;"
        );
        assert_eq!(escape("plain 0.1 d"), "plain 0.1 d");
    }

    #[test]
    fn strings_from_files_cannot_add_markup() {
        let evil = "<script>alert(1)</script>";
        let mut page = Page::new(evil);
        page.paragraph(evil);
        page.table(&[evil], &[vec![evil.to_string()]]);
        page.figure(evil, evil);
        page.grid(
            &[Card {
                pictures: vec![Picture {
                    src: evil.into(),
                    alt: evil.into(),
                }],
                caption: evil.into(),
                tags: vec![evil.into()],
            }],
            Some(&[(evil.into(), evil.into())]),
            false,
        );
        let html = page.render();
        assert!(!html.contains(evil));
        // The page's own scripts: the image check and the grid filter.
        assert_eq!(html.matches("<script>").count(), 2);
    }

    #[test]
    fn the_page_is_written_after_its_files() {
        let tmp = tempfile::tempdir().unwrap();
        let mut page = Page::new("t");
        page.figure("thumbs/a.svg", "a");
        let index = write_report(
            tmp.path(),
            &page,
            &[("thumbs/a.svg".into(), b"<svg/>".to_vec())],
        )
        .unwrap();
        assert!(tmp.path().join("thumbs/a.svg").is_file());
        assert!(
            std::fs::read_to_string(index)
                .unwrap()
                .contains("thumbs/a.svg")
        );
        let bad = write_report(tmp.path(), &page, &[("../x".into(), vec![])]);
        assert!(bad.is_err());
    }
}
