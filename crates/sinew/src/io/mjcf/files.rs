//! The files of an MJCF model: the main file and its `<include>`s, read within one byte budget
//! and spliced into the main document.

use super::MAX_INCLUDES;
use crate::io::xml::{self, Element, Fail, clip};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// The files of one model: the main file and its includes, read within one byte budget.
pub(crate) struct Files {
    main: Option<PathBuf>,
    paths: Vec<PathBuf>,
    seen: HashSet<PathBuf>,
    budget: u64,
    limit: u64,
    includes: usize,
}

impl Files {
    pub(crate) fn new(main: Option<&Path>, limit: u64) -> Files {
        Files {
            main: main.map(Path::to_path_buf),
            paths: main.map(|p| vec![p.to_path_buf()]).unwrap_or_default(),
            seen: HashSet::new(),
            budget: limit,
            limit,
            includes: 0,
        }
    }

    pub(crate) fn paths(&self) -> Vec<PathBuf> {
        self.paths.clone()
    }

    /// Reads file `path` (index `index`) as text within the budget.
    fn text(&mut self, path: &Path, index: usize) -> Result<String, Fail> {
        let bytes = crate::io::read_file(path, self.budget).map_err(|e| match e {
            crate::io::FileError::TooLarge { path, .. } => {
                Fail::File(crate::io::FileError::TooLarge {
                    path,
                    limit: self.limit,
                })
            }
            e => Fail::File(e),
        })?;
        self.budget -= bytes.len() as u64;
        xml::decode_text(bytes, index)
    }

    pub(crate) fn read_main(&mut self) -> Result<Element, Fail> {
        let path = self.main.clone().expect("a main file");
        if let Ok(c) = std::fs::canonicalize(&path) {
            self.seen.insert(c);
        }
        let text = self.text(&path, 0)?;
        xml::parse(&text, 0).map_err(|m| Fail::Parse(0, m))
    }

    /// The root `<mujoco>` element of the file an `<include file>` in file `from` names.
    fn include(&mut self, from: usize, line: u32, file: &str) -> Result<Element, Fail> {
        let at = |m: String| {
            Fail::Parse(
                from,
                format!("line {line}: <include file=\"{}\">: {m}", clip(file)),
            )
        };
        let Some(main) = self.main.clone() else {
            return Err(at("a model read from a string cannot include files".into()));
        };
        self.includes += 1;
        if self.includes > MAX_INCLUDES {
            return Err(at(format!("more than {MAX_INCLUDES} includes")));
        }
        let folder = match main.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let canon_folder = std::fs::canonicalize(&folder).map_err(|e| {
            at(format!(
                "cannot resolve the folder '{}': {e}",
                folder.display()
            ))
        })?;
        let target = folder.join(file);
        let canon = std::fs::canonicalize(&target)
            .map_err(|e| at(format!("cannot open '{}': {e}", target.display())))?;
        if !canon.starts_with(&canon_folder) {
            return Err(at(format!(
                "'{}' is outside the folder of the model ('{}'); includes must stay within it",
                canon.display(),
                canon_folder.display()
            )));
        }
        if !self.seen.insert(canon) {
            return Err(at(format!(
                "'{}' is included a second time (or includes itself)",
                target.display()
            )));
        }
        let index = self.paths.len();
        self.paths.push(target.clone());
        let text = self.text(&target, index)?;
        let root = xml::parse(&text, index).map_err(|m| Fail::Parse(index, m))?;
        if root.tag != "mujoco" {
            return Err(Fail::Parse(
                index,
                format!(
                    "line {}: an included file's root element must be <mujoco>, not <{}>",
                    root.line,
                    clip(&root.tag)
                ),
            ));
        }
        Ok(root)
    }
}

/// Replaces every `<include>` in `el`'s subtree with the children of the file's `<mujoco>`.
pub(super) fn expand(el: &mut Element, files: &mut Files) -> Result<(), Fail> {
    if !el.children.iter().any(|c| c.tag == "include") {
        for c in &mut el.children {
            expand(c, files)?;
        }
        return Ok(());
    }
    let old = std::mem::take(&mut el.children);
    for mut c in old {
        if c.tag == "include" {
            let Some(file) = c.attr("file") else {
                return Err(Fail::Parse(
                    c.file,
                    format!("line {}: <include> needs a file attribute", c.line),
                ));
            };
            let mut root = files.include(c.file, c.line, file)?;
            expand(&mut root, files)?;
            el.children.extend(root.children);
        } else {
            expand(&mut c, files)?;
            el.children.push(c);
        }
    }
    Ok(())
}
