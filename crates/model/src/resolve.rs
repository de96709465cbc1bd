//! Mesh URI resolution: relative paths, `file://`, `package://NAME/...`.

use std::path::{Path, PathBuf};

/// Where to look for ROS packages named in `package://` URIs.
#[derive(Debug, Clone, Default)]
pub struct PackagePaths {
    /// Directories searched (recursively, up to depth 4) for a `package.xml`
    /// whose `<name>` matches. Filled from `--package-path` and
    /// `ROS_PACKAGE_PATH`.
    pub dirs: Vec<PathBuf>,
}

impl PackagePaths {
    /// The directories in `ROS_PACKAGE_PATH` (colon separated), if set.
    pub fn from_env() -> Self {
        let dirs = std::env::var_os("ROS_PACKAGE_PATH")
            .map(|v| std::env::split_paths(&v).collect())
            .unwrap_or_default();
        Self { dirs }
    }

    /// Add directories given explicitly (searched before the environment's).
    pub fn with_dirs(mut self, dirs: &[PathBuf]) -> Self {
        let mut d = dirs.to_vec();
        d.append(&mut self.dirs);
        self.dirs = d;
        self
    }
}

/// Read the `<name>` of a `package.xml`.
fn package_name(package_xml: &Path) -> Option<String> {
    let text = std::fs::read_to_string(package_xml).ok()?;
    let start = text.find("<name>")? + "<name>".len();
    let end = text[start..].find("</name>")? + start;
    Some(text[start..end].trim().to_string())
}

fn is_package(dir: &Path, name: &str) -> bool {
    let px = dir.join("package.xml");
    px.is_file() && package_name(&px).as_deref() == Some(name)
}

fn search_down(dir: &Path, name: &str, depth: usize) -> Option<PathBuf> {
    if is_package(dir, name) {
        return Some(dir.to_path_buf());
    }
    if depth == 0 {
        return None;
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    entries.sort();
    // Prefer a directory named like the package.
    entries.sort_by_key(|p| p.file_name().map(|f| f != name).unwrap_or(true));
    entries.iter().find_map(|p| search_down(p, name, depth - 1))
}

/// Find the root directory of ROS package `name`: upward from `start`
/// (each ancestor and its direct children), then in `paths`.
pub fn find_package(name: &str, start: &Path, paths: &PackagePaths) -> Option<PathBuf> {
    let mut dir = Some(start);
    while let Some(d) = dir {
        if is_package(d, name) {
            return Some(d.to_path_buf());
        }
        let child = d.join(name);
        if is_package(&child, name) {
            return Some(child);
        }
        dir = d.parent();
    }
    paths.dirs.iter().find_map(|d| search_down(d, name, 4))
}

/// Resolve a mesh URI written in the URDF at `urdf_dir`.
/// Returns the path (existing) or a description of what was tried.
pub fn resolve_uri(uri: &str, urdf_dir: &Path, paths: &PackagePaths) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let Some(root) = find_package(pkg, urdf_dir, paths) else {
            return Err(format!(
                "no package.xml named '{pkg}' upward from {} or in the package path [{}]",
                urdf_dir.display(),
                paths
                    .dirs
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        let p = root.join(rel);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(p.display().to_string())
        };
    }
    let p = if let Some(rest) = uri.strip_prefix("file://") {
        let p = PathBuf::from(rest);
        if p.is_absolute() {
            p
        } else {
            urdf_dir.join(p)
        }
    } else {
        let p = PathBuf::from(uri);
        if p.is_absolute() {
            p
        } else {
            urdf_dir.join(p)
        }
    };
    if p.is_file() {
        Ok(p)
    } else {
        Err(p.display().to_string())
    }
}
