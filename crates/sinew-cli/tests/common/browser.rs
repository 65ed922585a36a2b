//! The real-browser tests' set-up: Debian's Chromium (installed with `apt-get` when missing, as
//! root), the viewer page's npm packages (three.js, playwright-core, pinned in
//! `crates/sinew-view/web/package.json`; `npm ci` when missing), and `SINEW_SKIP_BROWSER=1` to
//! skip. Without them a browser test fails saying what is missing.

use std::path::Path;
use std::process::{Command, Stdio};

pub const CHROMIUM: &str = "/usr/bin/chromium";

fn runs(program: &str, args: &[&str]) -> bool {
    Command::new(program)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

pub fn skip_hint() -> &'static str {
    "set SINEW_SKIP_BROWSER=1 to skip this test"
}

/// Installs Debian's chromium when it is missing, or fails saying how to.
pub fn ensure_chromium() {
    if !Path::new(CHROMIUM).exists() {
        install_chromium();
    }
}

/// Installs Debian's chromium with apt-get, or fails saying how to.
fn install_chromium() {
    if !runs("apt-get", &["--version"]) {
        panic!(
            "{CHROMIUM} is missing and apt-get is not available to install Debian's chromium; \
             install Chromium at {CHROMIUM}, or {}",
            skip_hint()
        );
    }
    eprintln!("installing Debian's chromium (apt-get update && apt-get install -y chromium)");
    let ok = runs("apt-get", &["update", "-qq"])
        && Command::new("apt-get")
            .args(["install", "-y", "-qq", "chromium"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .is_ok_and(|s| s.success());
    if !ok || !Path::new(CHROMIUM).exists() {
        panic!(
            "could not install Debian's chromium with apt-get (root is needed); install it, or {}",
            skip_hint()
        );
    }
}

/// `npm ci` in the viewer page's folder `web` unless its packages are installed.
pub fn ensure_node_modules(web: &Path) {
    ensure_npm(web, "playwright-core");
}

/// `npm ci` in `dir` (a folder with a pinned `package-lock.json`) unless the package `probe` is
/// installed there; fails saying what is missing.
pub fn ensure_npm(dir: &Path, probe: &str) {
    if !runs("node", &["--version"]) || !runs("npm", &["--version"]) {
        panic!(
            "Node.js and npm are needed for the browser, validator and three.js tests (and to \
             build the viewer's page); install them, or {}",
            skip_hint()
        );
    }
    if !dir.join("node_modules").join(probe).is_dir() {
        npm_ci(dir);
    }
}

/// `npm ci` in `dir`, or fails saying so.
fn npm_ci(dir: &Path) {
    eprintln!("running npm ci in {}", dir.display());
    let ok = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
        .current_dir(dir)
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "npm ci failed in {}; {}", dir.display(), skip_hint());
}

/// `SINEW_SKIP_BROWSER=1` is set (said on standard error).
pub fn browser_skipped() -> bool {
    let skip = std::env::var("SINEW_SKIP_BROWSER").as_deref() == Ok("1");
    if skip {
        eprintln!("browser test skipped: SINEW_SKIP_BROWSER=1");
    }
    skip
}
