//! The page's files, embedded in the binary at build time. Requests are answered only from this
//! table, by exact path: no file system path is ever formed from a URL.

/// One embedded file.
pub(crate) struct Asset {
    /// The URL path it is served at.
    pub path: &'static str,
    /// Its `Content-Type`.
    pub mime: &'static str,
    /// Its bytes.
    pub body: &'static [u8],
}

/// Why the page is missing (empty when it was built).
const MISSING: &str = include_str!(concat!(env!("OUT_DIR"), "/page-missing.txt"));

const INDEX: &[u8] = include_bytes!("../web/index.html");
const STYLE: &[u8] = include_bytes!("../web/style.css");
const APP: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/app.js"));

/// Every file the server answers with.
const ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        mime: "text/html; charset=utf-8",
        body: INDEX,
    },
    Asset {
        path: "/index.html",
        mime: "text/html; charset=utf-8",
        body: INDEX,
    },
    Asset {
        path: "/style.css",
        mime: "text/css; charset=utf-8",
        body: STYLE,
    },
    Asset {
        path: "/app.js",
        mime: "text/javascript; charset=utf-8",
        body: APP,
    },
];

/// The asset at exactly this path (query string already removed).
pub(crate) fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

/// `Ok` when the page was built into this binary, else why not.
pub(crate) fn page_status() -> Result<(), &'static str> {
    if cfg!(sinew_view_page) && !APP.is_empty() {
        Ok(())
    } else if MISSING.trim().is_empty() {
        Err("the viewer's page was not built into this binary")
    } else {
        Err(MISSING.trim())
    }
}
