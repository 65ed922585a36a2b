//! Builds the viewer's page: installs the pinned front-end packages with `npm ci` when
//! `web/node_modules` is missing, then bundles `web/src/main.js` with esbuild into `OUT_DIR`.
//!
//! This script never fails the build. When Node.js or npm is missing, or a step fails, it writes
//! the reason to `OUT_DIR/page-missing.txt` and leaves the `sinew_view_page` cfg unset, so the
//! library still builds and `sinew view` can say what is missing.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Said when Node.js or npm cannot be run.
const NO_NODE: &str =
    "Node.js and npm are needed to build the viewer's page; install them and rebuild";

fn main() {
    println!("cargo::rustc-check-cfg=cfg(sinew_view_page)");
    println!("cargo::rerun-if-changed=build.rs");
    for p in [
        "web/src",
        "web/index.html",
        "web/style.css",
        "web/build.mjs",
        "web/package.json",
        "web/package-lock.json",
    ] {
        println!("cargo::rerun-if-changed={p}");
    }
    println!("cargo::rerun-if-env-changed=PATH");
    println!("cargo::rerun-if-env-changed=SINEW_VIEW_NO_PAGE");

    let manifest = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let out = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_default());
    let web = manifest.join("web");
    let missing = out.join("page-missing.txt");
    let bundle = out.join("app.js");
    match build_page(&web, &bundle) {
        Ok(()) => {
            let _ = fs::write(&missing, "");
            println!("cargo::rustc-cfg=sinew_view_page");
        }
        Err(why) => {
            println!("cargo::warning=sinew-view: the viewer's page was not built: {why}");
            let _ = fs::write(&missing, why);
            let _ = fs::write(&bundle, "");
        }
    }
}

/// True when `program --version` runs and succeeds.
fn runs(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn build_page(web: &Path, bundle: &Path) -> Result<(), String> {
    if env::var_os("SINEW_VIEW_NO_PAGE").is_some() {
        return Err(format!("{NO_NODE} (SINEW_VIEW_NO_PAGE is set)"));
    }
    if !runs("node") || !runs("npm") {
        return Err(NO_NODE.to_string());
    }
    if !web.join("node_modules").join("esbuild").is_dir()
        || !web.join("node_modules").join("three").is_dir()
    {
        println!(
            "cargo::warning=sinew-view: web/node_modules is missing: running `npm ci` in {} (once)",
            web.display()
        );
        let out = Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund", "--loglevel=error"])
            .current_dir(web)
            .output()
            .map_err(|e| format!("could not run npm ci: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "`npm ci` in {} failed: {}",
                web.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    let out = Command::new("node")
        .arg("build.mjs")
        .arg(bundle)
        .current_dir(web)
        .output()
        .map_err(|e| format!("could not run node: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "bundling the page failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(())
}
