//! The candidate cache: `check` and `solve` of a spatial task keep the
//! generated candidate set in `<out>/candidates.cache`, and a later `solve`
//! of the same inputs by the same build reads it instead of generating
//! again (issue 12: "do not generate twice when `check` and `solve` run on
//! one task"). Generation is most of a dense spatial run (about 50 of the
//! dense task's 70 s); reading the cache takes a fraction of a second.
//!
//! # What is stored
//!
//! A key, then the generator's output without its pruned records: the
//! candidates (configurations, contacts, object poses at every pose of
//! S_B), the counts ([`GenStats`], [`SpatialGenReport`]) and the work counts
//! ([`GenWork`], the original generation's). MessagePack (`rmp-serde`)
//! writes every `f64` as its 8 bytes, so what is read is what was written,
//! bit for bit. The file is written atomically (temporary file + rename).
//!
//! # Why a key match is exact
//!
//! The key is the cache format, the task's fingerprint (SHA-256 of the task
//! file and of every file the task reads: hand URDF, hand description,
//! meshes, object files; [`task::fingerprint`]) and the SHA-256 of the
//! running executable. The generator is a deterministic function of those
//! inputs and that code, for any thread count (the search's contract,
//! `search::solve::run_spatial`), and its pruned records are only appended
//! when asked for (`record_pruned`), never changing what else it returns
//! (tested below). So a stored output under a matching key is what a new
//! generation would return with `record_pruned = false`, bit for bit, and
//! the run's table is the same table.
//!
//! Runs that need pruned records (`check`, `solve --pruned`) do not read
//! the cache: they generate, and write it. A file that is missing, foreign
//! (another key), truncated or unreadable is regenerated over, with a note
//! on stderr: the cache never turns into an error or into a different
//! answer. `--no-cache` neither reads nor writes it. The Python bindings and
//! `bench` do not use it (`bench` measures generation; inside Python the
//! executable is the interpreter, which does not identify our code).
//!
//! # Deterministic
//!
//! The same inputs and build give the same file, byte for byte.
//!
//! ```
//! use graspsynth::cache::CandidateCache;
//! // A run without a cache (the library default) generates every time.
//! let c = CandidateCache::off();
//! assert!(c.path().is_none());
//! ```

use candidates::candidate::{Candidate, GenStats};
use candidates::progress::WorkCounter;
use candidates::spatial_gen::{GenWork, SpatialGenReport, SpatialGenerated};
use candidates::spatial_setup::SpatialSetup;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The cache file's name in a run's output directory.
pub const CACHE_FILE: &str = "candidates.cache";

/// Format tag of the key; bump it when what is stored changes.
pub const CACHE_FORMAT: &str = "graspsynth.candidates-cache/1";

/// What a cache file was written for.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct CacheKey {
    /// [`CACHE_FORMAT`].
    format: String,
    /// The task fingerprint ([`task::fingerprint`]).
    fingerprint: String,
    /// SHA-256 of the executable that wrote it.
    build: String,
}

/// A run's candidate cache: where it lives, its key, whether it may be read.
#[derive(Debug, Clone)]
pub struct CandidateCache {
    file: Option<(PathBuf, CacheKey)>,
    read: bool,
    notes: bool,
}

/// How a generation was obtained ([`CandidateCache::generate`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheUse {
    /// Read from the cache file.
    Read,
    /// Generated (and written, when the cache is on).
    Generated,
}

impl CandidateCache {
    /// No cache: every run generates, nothing is written.
    pub fn off() -> Self {
        CandidateCache {
            file: None,
            read: false,
            notes: false,
        }
    }

    /// The cache `dir/candidates.cache` of inputs with fingerprint
    /// `fingerprint`, keyed also by the running executable's SHA-256 (off
    /// when the executable cannot be read). `read`: the run may use a
    /// stored generation (runs that record pruned candidates may not).
    /// `notes`: say on stderr when the cache is read or set aside.
    pub fn at(dir: &Path, fingerprint: &str, read: bool, notes: bool) -> Self {
        let Some(build) = build_id() else {
            return CandidateCache::off();
        };
        Self::with_build(dir, fingerprint, build, read, notes)
    }

    /// [`CandidateCache::at`] with the build identity given (tests).
    fn with_build(dir: &Path, fingerprint: &str, build: &str, read: bool, notes: bool) -> Self {
        CandidateCache {
            file: Some((
                dir.join(CACHE_FILE),
                CacheKey {
                    format: CACHE_FORMAT.into(),
                    fingerprint: fingerprint.into(),
                    build: build.into(),
                },
            )),
            read,
            notes,
        }
    }

    /// The cache file, if the cache is on.
    pub fn path(&self) -> Option<&Path> {
        self.file.as_ref().map(|(p, _)| p.as_path())
    }

    /// The generation of `s` (pruned records when `record_pruned`): read
    /// from the cache when it may be read and holds these inputs, else
    /// generated and (cache on) written to it. Never fails: a cache that
    /// cannot be read or written is set aside with a note.
    pub fn generate(
        &self,
        s: &SpatialSetup,
        record_pruned: bool,
        work: &WorkCounter,
    ) -> (SpatialGenerated, CacheUse) {
        if self.read && !record_pruned {
            if let Some(g) = self.load() {
                return (g, CacheUse::Read);
            }
        }
        let g = candidates::spatial_gen::generate_spatial_with(s, record_pruned, work);
        self.store(&g);
        (g, CacheUse::Generated)
    }

    /// The stored generation, if the file exists and holds this key.
    fn load(&self) -> Option<SpatialGenerated> {
        let (path, key) = self.file.as_ref()?;
        let f = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
            Err(e) => {
                self.note(&format!("cannot open {}: {e}; generating", path.display()));
                return None;
            }
        };
        let mut r = std::io::BufReader::new(f);
        let got: CacheKey = match rmp_serde::decode::from_read(&mut r) {
            Ok(k) => k,
            Err(e) => {
                self.note(&format!(
                    "{} is not a candidate cache ({e}); generating",
                    path.display()
                ));
                return None;
            }
        };
        if &got != key {
            let what = if got.format != key.format {
                "another cache format"
            } else if got.fingerprint != key.fingerprint {
                "other inputs (the task or a file it reads changed)"
            } else {
                "another build of graspsynth"
            };
            self.note(&format!(
                "{} was written for {what}; generating",
                path.display()
            ));
            return None;
        }
        let body = (|| -> Result<_, rmp_serde::decode::Error> {
            let candidates: Vec<Candidate> = rmp_serde::decode::from_read(&mut r)?;
            let stats: GenStats = rmp_serde::decode::from_read(&mut r)?;
            let report: SpatialGenReport = rmp_serde::decode::from_read(&mut r)?;
            let work: GenWork = rmp_serde::decode::from_read(&mut r)?;
            Ok(SpatialGenerated {
                candidates,
                stats,
                report,
                pruned: Vec::new(),
                work,
                finger_pruned: Vec::new(),
            })
        })();
        match body {
            Ok(g) => {
                self.note(&format!(
                    "candidates read from {} ({} candidates of an earlier run of these inputs; --no-cache generates)",
                    path.display(),
                    g.candidates.len()
                ));
                Some(g)
            }
            Err(e) => {
                self.note(&format!("{} is damaged ({e}); generating", path.display()));
                None
            }
        }
    }

    /// Writes `g` (without its pruned records) under this cache's key.
    fn store(&self, g: &SpatialGenerated) {
        let Some((path, key)) = &self.file else {
            return;
        };
        // In order: the key, the candidates, the counts, the report (with
        // field names: it omits empty fields), the work counts; streamed to
        // the file (the dense task's cache is about 100 MB).
        let written = search::io::write_atomic_with(path, |w| {
            (|| -> Result<(), rmp_serde::encode::Error> {
                rmp_serde::encode::write(w, key)?;
                rmp_serde::encode::write(w, &g.candidates)?;
                rmp_serde::encode::write(w, &g.stats)?;
                rmp_serde::encode::write_named(w, &g.report)?;
                rmp_serde::encode::write(w, &g.work)
            })()
            .map_err(std::io::Error::other)
        });
        if let Err(e) = written {
            self.note(&format!(
                "cannot write the candidate cache {}: {e} (the run goes on)",
                path.display()
            ));
        }
    }

    fn note(&self, text: &str) {
        if self.notes {
            eprintln!("note: {text}");
        }
    }
}

/// SHA-256 of the running executable, once per process (`None` if it
/// cannot be read).
fn build_id() -> Option<&'static str> {
    static ID: OnceLock<Option<String>> = OnceLock::new();
    ID.get_or_init(|| {
        let exe = std::env::current_exe().ok()?;
        let bytes = std::fs::read(exe).ok()?;
        Some(task::fingerprint::sha256_hex(&bytes))
    })
    .as_deref()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> SpatialSetup {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let t = task::Task::from_file(&root.join("tasks/small_sphere.toml")).unwrap();
        candidates::spatial_setup::spatial_setup(&t).unwrap()
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gs_cache_{}_{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The generation with its pruned records, and without: everything the
    /// cache keeps is the same (so a cache written by `check` serves
    /// `solve`), and a read-back is bit for bit the generation without
    /// records; a foreign key, a damaged file and `record_pruned` generate.
    #[test]
    fn cache_reads_back_the_generation_and_sets_foreign_files_aside() {
        let s = setup();
        let w = WorkCounter::default();
        let plain = candidates::spatial_gen::generate_spatial_with(&s, false, &w);
        assert!(plain.pruned.is_empty() && plain.finger_pruned.is_empty());
        assert!(!plain.candidates.is_empty());
        let dir = tmp("roundtrip");
        let c = CandidateCache::with_build(&dir, "fp-a", "build-1", true, false);
        // `check` (records kept) writes the cache ...
        let (rec, u) = c.generate(&s, true, &w);
        assert_eq!(u, CacheUse::Generated);
        assert!(
            !rec.finger_pruned.is_empty(),
            "the test task prunes fingers"
        );
        assert_eq!(rec.candidates, plain.candidates);
        assert_eq!(rec.stats, plain.stats);
        assert_eq!(rec.report, plain.report);
        assert_eq!(rec.work, plain.work);
        // ... and `solve` reads it: the same generation, bit for bit.
        let (got, u) = c.generate(&s, false, &w);
        assert_eq!(u, CacheUse::Read);
        let bits = |g: &SpatialGenerated| format!("{:?}", g.candidates);
        assert_eq!(bits(&got), bits(&plain));
        assert_eq!(got.candidates, plain.candidates);
        assert_eq!(got.stats, plain.stats);
        assert_eq!(got.report, plain.report);
        assert_eq!(got.work, plain.work);
        assert!(got.pruned.is_empty() && got.finger_pruned.is_empty());
        // A run that records pruned candidates generates anyway.
        assert_eq!(c.generate(&s, true, &w).1, CacheUse::Generated);
        // Other inputs or another build: the file is set aside.
        for (fp, b) in [("fp-b", "build-1"), ("fp-a", "build-2")] {
            let other = CandidateCache::with_build(&dir, fp, b, true, false);
            assert!(other.load().is_none(), "{fp} {b}");
        }
        // A truncated file is set aside, and overwritten by the next run.
        let path = c.path().unwrap().to_path_buf();
        let full = std::fs::read(&path).unwrap();
        std::fs::write(&path, &full[..full.len() / 2]).unwrap();
        assert!(c.load().is_none());
        std::fs::write(&path, b"not a cache").unwrap();
        assert!(c.load().is_none());
        assert_eq!(c.generate(&s, false, &w).1, CacheUse::Generated);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            full,
            "same inputs, same bytes"
        );
        assert_eq!(c.generate(&s, false, &w).1, CacheUse::Read);
        // Off: nothing read, nothing written.
        let off = CandidateCache::off();
        assert_eq!(off.generate(&s, false, &w).1, CacheUse::Generated);
        std::fs::remove_dir_all(&dir).ok();
    }
}
