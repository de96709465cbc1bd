//! The hand description: a small TOML file next to the URDF naming the palm
//! and the fingers (user documentation: docs/hand.md; `graspsynth describe`
//! writes a starting one).
//!
//! ```toml
//! palm = "base_link"            # optional; default: the URDF root link
//! [[finger]]
//! name = "index"
//! tip_link = "link_3.0_tip"
//! tip_point = [0.0, 0.0, 0.0]   # in the tip link frame, m (default origin)
//! tip_radius = 0.012            # m (default 0)
//! [locked]                      # optional: hold joints off the finger chains
//! some_joint = 0.3              # rad or m (default: 0 clamped into limits)
//! ```
//!
//! Without a description, every leaf link whose chain from the palm has at
//! least one moving joint is a finger, tip point at the leaf's origin,
//! radius 0.

use crate::error::ModelError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One finger entry of a hand description.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FingerDesc {
    /// Finger name (unique).
    pub name: String,
    /// URDF name of the tip link.
    pub tip_link: String,
    /// Tip point in the tip link frame (m).
    #[serde(default)]
    pub tip_point: [f64; 3],
    /// Tip radius (m), >= 0.
    #[serde(default)]
    pub tip_radius: f64,
}

/// A hand description (see the module documentation for the format).
#[derive(Debug, Clone, Deserialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HandDesc {
    /// Palm link name (default: the URDF root).
    #[serde(default)]
    pub palm: Option<String>,
    /// Fingers, in the order their coordinates appear in q.
    #[serde(default, rename = "finger")]
    pub fingers: Vec<FingerDesc>,
    /// Values for moving joints that are not on a finger chain (rad or m).
    #[serde(default)]
    pub locked: BTreeMap<String, f64>,
    /// File it came from (not part of the TOML).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl HandDesc {
    /// Parse a description from TOML text; `path` is used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ModelError> {
        if looks_like_task(text) {
            return Err(ModelError::DescriptionParse {
                path: path.to_path_buf(),
                message: "this is a graspsynth task file (it has `mode` and `[hand]`), not a hand description (`palm`, `[[finger]]`, `[locked]`)".into(),
            });
        }
        let mut d: HandDesc = toml::from_str(text).map_err(|e| ModelError::DescriptionParse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        d.source = Some(path.to_path_buf());
        for f in &d.fingers {
            let bad = |what: String| ModelError::Description {
                path: path.to_path_buf(),
                element: format!("finger '{}'", f.name),
                what,
            };
            if f.tip_point.iter().any(|v| !v.is_finite()) {
                return Err(bad("tip_point must be finite".into()));
            }
            if !(f.tip_radius.is_finite() && f.tip_radius >= 0.0) {
                return Err(bad(format!(
                    "tip_radius must be >= 0 (got {})",
                    f.tip_radius
                )));
            }
        }
        let mut names: Vec<&str> = d.fingers.iter().map(|f| f.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(ModelError::Description {
                path: path.to_path_buf(),
                element: format!("finger '{}'", w[0]),
                what: "finger name used twice".into(),
            });
        }
        Ok(d)
    }

    /// Read a description file.
    pub fn from_file(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }
}

/// Whether TOML text is a graspsynth task file (top-level `mode` and a
/// `[hand]` table) rather than a hand description.
pub fn looks_like_task(text: &str) -> bool {
    match text.parse::<toml::Table>() {
        Ok(t) => t.contains_key("mode") && t.get("hand").is_some_and(|h| h.is_table()),
        Err(_) => false,
    }
}
