//! Identity of a task's inputs: SHA-256 of every file a run reads and the
//! task fingerprint built from them (docs/table.md, "Inputs and
//! fingerprint").
//!
//! The fingerprint is content-only: moving or renaming the files (a fresh
//! clone elsewhere) keeps it; changing one byte of the task file or of any
//! input file (hand URDF, hand description, meshes, object file) changes it.
//! It does not cover command-line overrides (`--top`, `--solver`, ...) or
//! the tool's version; a table records those separately. Shards and merges
//! of one task (issue 15) compare fingerprints to tell whether two tables
//! were computed from the same inputs.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Tag hashed first into every fingerprint; bump it if the recipe changes.
pub const FINGERPRINT_FORMAT: &str = "graspsynth.fingerprint/1";

/// One file a run read.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    /// What the file is: `task`, `hand.urdf`, `hand.description`,
    /// `hand.mesh`, `object.mesh`, `object.urdf`, `object.urdf.mesh`.
    pub role: String,
    /// The path as written where it was named (the task key's value, the
    /// URDF's mesh URI, or the command-line argument for the task itself).
    pub given: String,
    /// Absolute, canonical path of the file read.
    pub path: PathBuf,
    /// SHA-256 of the file's bytes, lowercase hex (64 characters).
    pub sha256: String,
}

/// An input file that cannot be read for hashing.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot read {role} for hashing: {source}")]
pub struct HashError {
    /// The file.
    pub path: PathBuf,
    /// Its role (see [`InputFile::role`]).
    pub role: String,
    /// Underlying error.
    #[source]
    pub source: std::io::Error,
}

/// SHA-256 of `bytes`, lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(2 * d.len());
    for b in d {
        let _ = write!(s, "{b:02x}");
    }
    s
}

impl InputFile {
    /// Read and hash `path` (named `given` where it was written).
    pub fn read(role: &str, given: &str, path: &Path) -> Result<InputFile, HashError> {
        let err = |source| HashError {
            path: path.to_path_buf(),
            role: role.to_string(),
            source,
        };
        let bytes = std::fs::read(path).map_err(err)?;
        let abs = std::fs::canonicalize(path).map_err(err)?;
        Ok(InputFile {
            role: role.to_string(),
            given: given.to_string(),
            path: abs,
            sha256: sha256_hex(&bytes),
        })
    }
}

/// The task fingerprint: SHA-256 (lowercase hex) of the text
/// `graspsynth.fingerprint/1\n` followed by one line `<role> <sha256>\n`
/// per input file in the order given (the task file first, then the other
/// inputs in the order a run reads them; duplicates of one file removed by
/// the caller). Paths do not enter it.
pub fn fingerprint(inputs: &[InputFile]) -> String {
    let mut h = Sha256::new();
    h.update(FINGERPRINT_FORMAT.as_bytes());
    h.update(b"\n");
    for f in inputs {
        h.update(f.role.as_bytes());
        h.update(b" ");
        h.update(f.sha256.as_bytes());
        h.update(b"\n");
    }
    hex(&h.finalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_strings() {
        // FIPS 180-2 test vectors.
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    fn file(role: &str, sha: &str) -> InputFile {
        InputFile {
            role: role.into(),
            given: "x".into(),
            path: PathBuf::from("/x"),
            sha256: sha.into(),
        }
    }

    #[test]
    fn fingerprint_is_the_documented_recipe_and_ignores_paths() {
        let a = [file("task", "aa"), file("hand.urdf", "bb")];
        let expect = sha256_hex(b"graspsynth.fingerprint/1\ntask aa\nhand.urdf bb\n");
        assert_eq!(fingerprint(&a), expect);
        let mut moved = a.clone();
        moved[1].path = PathBuf::from("/elsewhere/hand.urdf");
        moved[1].given = "../hand.urdf".into();
        assert_eq!(fingerprint(&moved), expect);
        let mut changed = a.clone();
        changed[1].sha256 = "bc".into();
        assert_ne!(fingerprint(&changed), expect);
    }

    #[test]
    fn read_hashes_the_bytes_and_makes_the_path_absolute() {
        let dir = std::env::temp_dir().join(format!("task_fp_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.toml");
        std::fs::write(&p, b"abc").unwrap();
        let f = InputFile::read("task", "t.toml", &p).unwrap();
        assert_eq!(f.sha256, sha256_hex(b"abc"));
        assert!(f.path.is_absolute());
        assert_eq!(f.given, "t.toml");
        let e = InputFile::read("task", "none.toml", &dir.join("none.toml")).unwrap_err();
        assert!(e.to_string().contains("none.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
