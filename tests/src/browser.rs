//! Headless Chromium for the report tests: load a page from disk, let its scripts run, and
//! read back its DOM, its console errors and a screenshot.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The Chromium binary: `$PAM_CHROMIUM`, else the first of `chromium`, `chromium-browser`,
/// `google-chrome` on the `PATH`. `None` (the test says it skips) when there is none; under
/// `CI=true` a missing browser panics instead, since `.ci/run` installs Debian's `chromium`.
pub fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("PAM_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        for dir in std::env::split_paths(&path) {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("headless Chromium is missing: install Debian's chromium or set PAM_CHROMIUM");
    }
    eprintln!("skipping the browser check: no chromium (set PAM_CHROMIUM)");
    None
}

/// What the browser made of a page.
#[derive(Debug)]
pub struct Loaded {
    /// The DOM after the page's scripts ran.
    pub dom: String,
    /// Messages the page logged as console errors, and failed loads.
    pub console_errors: Vec<String>,
}

impl Loaded {
    /// The images the page found broken (its own check writes `data-broken-images`).
    pub fn broken_images(&self) -> Option<usize> {
        let at = self.dom.find("data-broken-images=\"")? + "data-broken-images=\"".len();
        let end = self.dom[at..].find('"')? + at;
        self.dom[at..end].parse().ok()
    }
}

fn headless(browser: &Path, profile: &Path) -> Command {
    let mut cmd = Command::new(browser);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--hide-scrollbars",
        "--allow-file-access-from-files",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    cmd
}

/// Loads `page` (a file) in `browser`, waits for its load event and scripts, and returns its
/// DOM and console errors; writes a screenshot of the top `height` pixels to `screenshot`.
pub fn load(browser: &Path, page: &Path, screenshot: &Path, height: u32) -> Loaded {
    let page = page.canonicalize().expect("the page exists");
    let url = format!("file://{}", page.display());
    let profile = tempfile::tempdir().expect("a temporary profile");
    let out = headless(browser, profile.path())
        .args([
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=5000",
            "--dump-dom",
        ])
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(out.status.success(), "chromium failed on {url}: {out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Console messages arrive as `...:INFO:CONSOLE(line)] "message", source: ...`; the
    // level of console.error is not in that line, so every page message counts, and so do
    // the network errors of missing files.
    let console_errors = stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE(") || l.contains("ERR_FILE_NOT_FOUND"))
        .map(str::to_string)
        .collect();
    let shot = headless(browser, profile.path())
        .arg(format!("--window-size=1280,{height}"))
        .arg(format!("--screenshot={}", screenshot.display()))
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        shot.status.success(),
        "chromium screenshot failed on {url}: {shot:?}"
    );
    Loaded {
        dom: String::from_utf8_lossy(&out.stdout).into_owned(),
        console_errors,
    }
}
