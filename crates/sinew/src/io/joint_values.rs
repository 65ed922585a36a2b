//! Joint values files: a configuration by joint name, as `sinew solve --out FILE.json` writes it
//! and `sinew solve --from FILE.json` reads it.
//!
//! The document is a JSON object, either `{"joint_values": {...}, ...}` (other keys are ignored,
//! so `solve --json` output serves too) or the bare map. Each joint name maps to a number (a
//! revolute or prismatic joint) or an array of numbers (`[w, x, y, z]` for a ball joint,
//! `[x, y, z, w, x, y, z]` for a free joint), the layout of [`Model::joint_values`]. Whether the
//! names and counts fit a model is checked by [`Model::set_joint_values`].
//!
//! [`Model::joint_values`]: crate::model::Model::joint_values
//! [`Model::set_joint_values`]: crate::model::Model::set_joint_values

use super::file::{FileError, read_text};
use crate::math::Real;
use std::path::Path;

/// Why a joint values document was refused.
#[derive(Debug, thiserror::Error)]
pub enum JointValuesError {
    /// The file could not be read (missing, not a regular file, too large).
    #[error("{0}")]
    File(#[from] FileError),
    /// Not JSON.
    #[error("not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// JSON, but not an object of joint values.
    #[error(
        "expected a JSON object of joint values ({{\"joint_values\": {{\"joint\": [numbers], ...}}}})"
    )]
    NotAnObject,
    /// `"joint_values"` is there but is not an object.
    #[error("\"joint_values\" must be an object of joint names to values")]
    NotAMap,
    /// A joint's value is not a number or an array of numbers.
    #[error("joint '{joint}' must have a number or an array of numbers")]
    BadValue {
        /// The joint name.
        joint: String,
    },
}

/// The joint values of a document, in the document's order.
pub fn parse_joint_values(text: &str) -> Result<Vec<(String, Vec<Real>)>, JointValuesError> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let serde_json::Value::Object(top) = &value else {
        return Err(JointValuesError::NotAnObject);
    };
    let map = match top.get("joint_values") {
        Some(serde_json::Value::Object(m)) => m,
        Some(_) => return Err(JointValuesError::NotAMap),
        None => top,
    };
    let mut out = Vec::with_capacity(map.len());
    for (name, v) in map {
        let bad = || JointValuesError::BadValue {
            joint: name.clone(),
        };
        let values = match v {
            serde_json::Value::Number(n) => vec![n.as_f64().ok_or_else(bad)?],
            serde_json::Value::Array(a) => a
                .iter()
                .map(|x| x.as_f64().ok_or_else(bad))
                .collect::<Result<Vec<_>, _>>()?,
            _ => return Err(bad()),
        };
        out.push((name.clone(), values));
    }
    Ok(out)
}

/// Reads and parses a joint values file (a regular file of at most `max_bytes`).
pub fn load_joint_values(
    path: &Path,
    max_bytes: u64,
) -> Result<Vec<(String, Vec<Real>)>, JointValuesError> {
    parse_joint_values(&read_text(path, max_bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_layouts_read_and_bad_documents_are_refused() {
        let wrapped = r#"{"model": "m", "joint_values": {"a": 0.5, "b": [1, 0, 0, 0]}}"#;
        let bare = r#"{"a": 0.5, "b": [1, 0, 0, 0]}"#;
        let want = vec![
            ("a".to_string(), vec![0.5]),
            ("b".to_string(), vec![1.0, 0.0, 0.0, 0.0]),
        ];
        assert_eq!(parse_joint_values(wrapped).unwrap(), want);
        assert_eq!(parse_joint_values(bare).unwrap(), want);
        assert!(matches!(
            parse_joint_values("[1, 2]"),
            Err(JointValuesError::NotAnObject)
        ));
        assert!(matches!(
            parse_joint_values(r#"{"joint_values": [1]}"#),
            Err(JointValuesError::NotAMap)
        ));
        assert!(matches!(
            parse_joint_values(r#"{"a": "x"}"#),
            Err(JointValuesError::BadValue { joint }) if joint == "a"
        ));
        assert!(matches!(
            parse_joint_values(r#"{"a": [1, null]}"#),
            Err(JointValuesError::BadValue { .. })
        ));
        let e = parse_joint_values("{\"a\": \n 1,").unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
    }
}
