//! `graspsynth._native`: the Rust side of the Python package `graspsynth`.
//!
//! Thin on purpose: every function takes and returns plain strings (task
//! TOML text, table.json text in the CLI's format, JSON reports) and calls
//! the same library functions as the `graspsynth` command line, with the
//! GIL released (`Python::detach`) for the whole of the Rust work. The
//! Python package (python/graspsynth) builds objects and numpy arrays on
//! top. Every error is a `graspsynth.GraspsynthError` carrying the message
//! the CLI prints after `error: `.

use anyhow::{Context, Result};
use graspsynth::batch::error_message;
use graspsynth::run::{parse_shard, RunArgs};
use graspsynth::table::TableFile;
use pyo3::conversion::FromPyObjectOwned;
use pyo3::exceptions::{PyRuntimeError, PyTypeError};
use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyDict, PyTuple};
use std::ffi::CStr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pyo3::create_exception!(
    graspsynth,
    GraspsynthError,
    pyo3::exceptions::PyException,
    "An error of graspsynth (bad task, unreadable input, failed merge...), with the CLI's message."
);

/// The CLI's one-line message of `e` as a Python exception.
fn py_err(e: anyhow::Error) -> PyErr {
    GraspsynthError::new_err(error_message(&e))
}

/// Run `f` without the GIL (other Python threads run meanwhile); its error
/// becomes a `GraspsynthError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T> + Send) -> PyResult<T> {
    py.detach(f).map_err(py_err)
}

/// Parse and validate task text. The run hashes the task file at `path`
/// into the table's fingerprint, so the file must still hold this text.
fn task_of(text: &str, path: &str) -> Result<task::Task> {
    let t = task::Task::from_toml_str(text, Path::new(path))?;
    let now = std::fs::read_to_string(path).with_context(|| format!("cannot read {path}"))?;
    anyhow::ensure!(
        now == text,
        "{path}: the task file changed since it was loaded (load it again)"
    );
    Ok(t)
}

/// `{name, mode}` of a task, as JSON.
fn info_of(t: &task::Task) -> String {
    let mode = match t.file.mode {
        task::TaskMode::Planar => "planar",
        task::TaskMode::Spatial => "spatial",
    };
    serde_json::json!({"name": t.name, "mode": mode}).to_string()
}

/// A temporary output directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir> {
        static N: AtomicU64 = AtomicU64::new(0);
        let d = std::env::temp_dir().join(format!(
            "graspsynth_py_{}_{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
        Ok(TempDir(d))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Read and validate a task file (as `graspsynth solve` does). Returns
/// `(text, info)`: the file's text and JSON `{name, mode}`.
fn task_load(py: Python<'_>, path: String) -> PyResult<(String, String)> {
    detached(py, || {
        let t = task::Task::from_file(Path::new(&path))?;
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {path}"))?;
        Ok((text, info_of(&t)))
    })
}

/// Validate task text as the file `path` (which must hold it). Returns
/// JSON `{name, mode}`.
fn task_info(py: Python<'_>, text: String, path: String) -> PyResult<String> {
    detached(py, || Ok(info_of(&task_of(&text, &path)?)))
}

/// TOML text of a task given as JSON with the TOML's keys: the path keys of
/// `[hand]` / `[object]` made absolute against `base_dir`, validated as a
/// task file in `base_dir` named `<name>.toml`.
fn task_text_from_json(py: Python<'_>, json: String, base_dir: String) -> PyResult<String> {
    detached(py, || {
        let v: serde_json::Value =
            serde_json::from_str(&json).context("a task dict must hold JSON-like values")?;
        let mut t: toml::Table = toml::Value::try_from(v)
            .ok()
            .and_then(|v| v.try_into().ok())
            .context(
                "a task dict must be a dict of TOML values (str, int, float, bool, list, dict; no None)",
            )?;
        let dir = Path::new(&base_dir);
        for k in ["hand", "object"] {
            if let Some(toml::Value::Table(x)) = t.get_mut(k) {
                graspsynth::batch::absolute_paths(x, dir);
            }
        }
        let text = toml::to_string(&t)?;
        let name = t.get("name").and_then(|n| n.as_str()).unwrap_or("task");
        task::Task::from_toml_str(&text, &dir.join(format!("{name}.toml")))?;
        Ok(text)
    })
}

/// The keys of TOML text as JSON (a task's dict).
fn toml_to_json(py: Python<'_>, text: String) -> PyResult<String> {
    detached(py, || {
        let t: toml::Table = toml::from_str(&text).context("not TOML")?;
        Ok(serde_json::to_string(&t)?)
    })
}

/// Solve a task (`graspsynth solve`). `options`: JSON `{top, threads,
/// shard, bound, out, progress, exhaustive, solver, detail}` (each
/// optional). Returns table.json's text.
fn solve(py: Python<'_>, text: String, path: String, options: String) -> PyResult<String> {
    detached(py, || {
        let o: serde_json::Value = serde_json::from_str(&options).context("solve options")?;
        let t = task_of(&text, &path)?;
        let tmp;
        let out = match o["out"].as_str() {
            Some(d) => PathBuf::from(d),
            None => {
                tmp = TempDir::new()?;
                tmp.0.clone()
            }
        };
        let solver = match o["solver"].as_str() {
            None => None,
            Some("reduced") => Some(task::SolverKind::Reduced),
            Some("clarabel") => Some(task::SolverKind::Clarabel),
            Some(s) => anyhow::bail!("solver '{s}': expected 'reduced' or 'clarabel'"),
        };
        let count = |k: &str| -> Result<Option<usize>> {
            match &o[k] {
                serde_json::Value::Null => Ok(None),
                v => v
                    .as_u64()
                    .map(|n| Some(n as usize))
                    .with_context(|| format!("{k} = {v}: expected a whole number >= 0")),
            }
        };
        let args = RunArgs {
            task: PathBuf::from(&path),
            top: count("top")?,
            threads: count("threads")?,
            exhaustive: o["exhaustive"].as_bool().unwrap_or(false),
            out: Some(out),
            progress: o["progress"].as_bool().unwrap_or(false),
            solver,
            detail: o["detail"].as_bool().unwrap_or(false),
            shard: o["shard"]
                .as_str()
                .map(|s| parse_shard(s, |v| std::env::var(v).ok()))
                .transpose()?,
            bound: o["bound"].as_f64(),
            ..Default::default()
        };
        let (table, _) = graspsynth::run::run_solve_task(&t, &args)?;
        Ok(serde_json::to_string_pretty(&table)? + "\n")
    })
}

/// `graspsynth check`: JSON `{report, pruned_csv, passing, why}`.
fn check(
    py: Python<'_>,
    text: String,
    path: String,
    threads: Option<usize>,
    progress: bool,
) -> PyResult<String> {
    detached(py, || {
        let t = task_of(&text, &path)?;
        let tmp = TempDir::new()?;
        let c = graspsynth::run::run_check_task(
            &t,
            &RunArgs {
                task: PathBuf::from(&path),
                threads,
                progress,
                out: Some(tmp.0.clone()),
                ..Default::default()
            },
        )?;
        let csv = std::fs::read_to_string(&c.path)
            .with_context(|| format!("cannot read {}", c.path.display()))?;
        Ok(serde_json::json!({
            "report": c.report, "pruned_csv": csv, "passing": c.passing, "why": c.why,
        })
        .to_string())
    })
}

/// Merge shard tables (`graspsynth merge`): `(name, table.json text)` each,
/// the name for the messages. Returns the merged table.json's text.
fn merge(py: Python<'_>, tables: Vec<(String, String)>) -> PyResult<String> {
    detached(py, || {
        let t = tables
            .iter()
            .map(|(name, j)| {
                Ok((
                    PathBuf::from(name),
                    graspsynth::render::parse_table(j, name)?,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        let m = graspsynth::merge::merge_tables(&t)?;
        Ok(serde_json::to_string_pretty(&m)? + "\n")
    })
}

/// A table's text exactly as the CLI writes it (parsed, checked,
/// re-serialised).
fn table_text(py: Python<'_>, json: String) -> PyResult<String> {
    detached(py, || {
        let t = graspsynth::render::parse_table(&json, "table")?;
        Ok(serde_json::to_string_pretty(&t)? + "\n")
    })
}

/// Read a table.json (checked), returning its text as the CLI writes it.
fn read_table(py: Python<'_>, path: String) -> PyResult<String> {
    detached(py, || {
        let t = graspsynth::render::read_table(Path::new(&path))?;
        Ok(serde_json::to_string_pretty(&t)? + "\n")
    })
}

/// Write table.json and table.csv into `dir` (created) atomically.
fn write_table(py: Python<'_>, json: String, dir: String) -> PyResult<()> {
    detached(py, || {
        let t: TableFile = graspsynth::render::parse_table(&json, "table")?;
        graspsynth::run::check_out_dir(Path::new(&dir))?;
        graspsynth::run::write_table(Path::new(&dir), &t)
    })
}

/// `graspsynth inspect --json`: the report's JSON (docs/inspect.md). `q`:
/// JSON object joint name -> value (rad or m); other joints 0 clamped into
/// their limits. `gravity` in the palm frame (m/s^2).
fn inspect(
    py: Python<'_>,
    urdf: String,
    hand: Option<String>,
    q: Option<String>,
    gravity: [f64; 3],
    package_path: Vec<String>,
) -> PyResult<String> {
    detached(py, || {
        let pp: Vec<PathBuf> = package_path.iter().map(PathBuf::from).collect();
        let q = match q {
            Some(j) => {
                let m: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&j)
                    .context("q: a dict of joint name -> value (rad or m)")?;
                let parts = m
                    .iter()
                    .map(|(k, v)| {
                        let x = v
                            .as_f64()
                            .with_context(|| format!("q['{k}'] = {v}: not a number"))?;
                        Ok(format!("{k}={x:?}"))
                    })
                    .collect::<Result<Vec<_>>>()?;
                Some(parts.join(","))
            }
            None => None,
        };
        let r = graspsynth::inspect_hand(
            Path::new(&urdf),
            hand.as_deref().map(Path::new),
            &pp,
            q.as_deref(),
            gravity.into(),
        )?;
        Ok(serde_json::to_string(&r)?)
    })
}

/// A batch's plan: JSON `{dir, name, pairs: [{pair, hand, object}]}`.
fn batch_plan(py: Python<'_>, manifest: String, out: Option<String>) -> PyResult<String> {
    detached(py, || {
        let p = graspsynth::batch::plan(Path::new(&manifest), out.as_deref().map(Path::new))?;
        let pairs: Vec<_> = p
            .pairs
            .iter()
            .map(|x| serde_json::json!({"pair": x.pair, "hand": x.hand, "object": x.object}))
            .collect();
        Ok(serde_json::json!({"dir": p.dir, "name": p.name, "pairs": pairs}).to_string())
    })
}

/// Run pair `i` of a batch (as one step of `graspsynth batch`); the index
/// row's JSON. A failing pair is not an error: its row has `error`.
fn batch_pair(
    py: Python<'_>,
    manifest: String,
    i: usize,
    out: Option<String>,
    threads: Option<usize>,
    force: bool,
) -> PyResult<String> {
    detached(py, || {
        let p = graspsynth::batch::plan(Path::new(&manifest), out.as_deref().map(Path::new))?;
        anyhow::ensure!(
            i < p.pairs.len(),
            "{manifest}: no pair {i} (the batch has {})",
            p.pairs.len()
        );
        std::fs::create_dir_all(&p.dir)
            .with_context(|| format!("cannot create {}", p.dir.display()))?;
        let row = graspsynth::batch::run_planned(&p, i, threads, force);
        Ok(serde_json::to_string(&row)?)
    })
}

/// Write a batch's index.json / index.csv from its rows (a JSON list of
/// index rows, in the plan's order); returns index.json's text.
fn batch_index(
    py: Python<'_>,
    manifest: String,
    rows: String,
    out: Option<String>,
) -> PyResult<String> {
    detached(py, || {
        let p = graspsynth::batch::plan(Path::new(&manifest), out.as_deref().map(Path::new))?;
        let rows: Vec<graspsynth::batch::IndexRow> =
            serde_json::from_str(&rows).context("batch index rows")?;
        let ix = graspsynth::batch::index_of(&p, rows, true);
        graspsynth::batch::write_index(&p.dir, &ix)?;
        Ok(serde_json::to_string_pretty(&ix)? + "\n")
    })
}

/// The whole batch in this process (`graspsynth batch`); index.json's text.
fn batch(
    py: Python<'_>,
    manifest: String,
    out: Option<String>,
    threads: Option<usize>,
    progress: bool,
    force: bool,
) -> PyResult<String> {
    detached(py, || {
        let (ix, _) = graspsynth::batch::run_batch(&graspsynth::BatchArgs {
            manifest: PathBuf::from(manifest),
            out: out.map(PathBuf::from),
            threads,
            force,
            quiet: !progress,
        })?;
        Ok(serde_json::to_string_pretty(&ix)? + "\n")
    })
}

// ---------------------------------------------------------------------------
// The module, without PyO3's proc macros. `#[pyfunction]`/`#[pymodule]`
// (pyo3's `macros` feature) need syn's `extra-traits` and `visit-mut`
// features; cargo unifies a proc-macro dependency's features over the whole
// build, so they would change syn for serde_derive, thiserror-impl and
// clap_derive and recompile every crate above them (serde, nalgebra,
// parry...) between `cargo build -p graspsynth` and a workspace build. The
// functions are registered as closures (`PyCFunction::new_closure`) over a
// small argument parser instead, and the module is made by the C API's
// single-phase initialisation.

/// The positional-or-keyword arguments of a call, by parameter name.
struct Args<'a, 'py> {
    /// The function's name (for messages).
    f: &'static str,
    /// Its parameters, in order.
    names: &'static [&'static str],
    args: &'a Bound<'py, PyTuple>,
    kwargs: Option<&'a Bound<'py, PyDict>>,
}

impl<'a, 'py> Args<'a, 'py> {
    /// Check the call's shape: not too many positional arguments, no
    /// unknown or repeated keyword.
    fn new(
        f: &'static str,
        names: &'static [&'static str],
        args: &'a Bound<'py, PyTuple>,
        kwargs: Option<&'a Bound<'py, PyDict>>,
    ) -> PyResult<Self> {
        if args.len() > names.len() {
            return Err(PyTypeError::new_err(format!(
                "{f}() takes at most {} arguments ({} given)",
                names.len(),
                args.len()
            )));
        }
        if let Some(kw) = kwargs {
            for k in kw.keys() {
                let k: String = k.extract()?;
                match names.iter().position(|n| *n == k) {
                    None => {
                        return Err(PyTypeError::new_err(format!(
                            "{f}() got an unexpected keyword argument '{k}'"
                        )))
                    }
                    Some(i) if i < args.len() => {
                        return Err(PyTypeError::new_err(format!(
                            "{f}() got multiple values for argument '{k}'"
                        )))
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(Args {
            f,
            names,
            args,
            kwargs,
        })
    }

    /// Argument `i`, `None` when absent or `None`.
    fn opt<T: FromPyObjectOwned<'py>>(&self, i: usize) -> PyResult<Option<T>> {
        let item = if i < self.args.len() {
            Some(self.args.get_item(i)?)
        } else {
            match self.kwargs {
                Some(kw) => kw.get_item(self.names[i])?,
                None => None,
            }
        };
        match item {
            Some(v) if !v.is_none() => v.extract::<T>().map(Some).map_err(|e| {
                let e: PyErr = e.into();
                PyTypeError::new_err(format!(
                    "{}(): argument '{}': {}",
                    self.f,
                    self.names[i],
                    e.value(self.args.py())
                ))
            }),
            _ => Ok(None),
        }
    }

    /// Required argument `i`.
    fn req<T: FromPyObjectOwned<'py>>(&self, i: usize) -> PyResult<T> {
        self.opt(i)?.ok_or_else(|| {
            PyTypeError::new_err(format!(
                "{}() missing required argument '{}'",
                self.f, self.names[i]
            ))
        })
    }
}

/// Add function `name(params...)` to the module.
fn add<F, R>(
    m: &Bound<'_, PyModule>,
    name: &'static CStr,
    doc: &'static CStr,
    params: &'static [&'static str],
    f: F,
) -> PyResult<()>
where
    F: for<'a, 'py> Fn(Python<'py>, &Args<'a, 'py>) -> PyResult<R> + Send + Sync + 'static,
    R: for<'py> IntoPyObject<'py>,
{
    let fname = name.to_str().expect("ASCII function name");
    let closure = move |args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>| {
        let a = Args::new(fname, params, args, kwargs)?;
        f(args.py(), &a)
    };
    let func = PyCFunction::new_closure(m.py(), Some(name), Some(doc), closure)?;
    m.add(fname, func)
}

/// Fill the module.
fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GraspsynthError", m.py().get_type::<GraspsynthError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TABLE_FORMAT", graspsynth::table::TABLE_FORMAT)?;
    add(
        m,
        c"task_load",
        c"task_load(path) -> (text, info_json): read and validate a task file.",
        &["path"],
        |py, a| task_load(py, a.req(0)?),
    )?;
    add(
        m,
        c"task_info",
        c"task_info(text, path) -> info_json: validate task text as the file at path.",
        &["text", "path"],
        |py, a| task_info(py, a.req(0)?, a.req(1)?),
    )?;
    add(
        m,
        c"task_text_from_json",
        c"task_text_from_json(json, base_dir) -> toml_text: a task from its keys.",
        &["json", "base_dir"],
        |py, a| task_text_from_json(py, a.req(0)?, a.req(1)?),
    )?;
    add(
        m,
        c"toml_to_json",
        c"toml_to_json(text) -> json: the keys of TOML text.",
        &["text"],
        |py, a| toml_to_json(py, a.req(0)?),
    )?;
    add(
        m,
        c"solve",
        c"solve(text, path, options_json) -> table_json: graspsynth solve.",
        &["text", "path", "options"],
        |py, a| solve(py, a.req(0)?, a.req(1)?, a.req(2)?),
    )?;
    add(
        m,
        c"check",
        c"check(text, path, threads=None, progress=False) -> json: graspsynth check.",
        &["text", "path", "threads", "progress"],
        |py, a| {
            check(
                py,
                a.req(0)?,
                a.req(1)?,
                a.opt(2)?,
                a.opt(3)?.unwrap_or(false),
            )
        },
    )?;
    add(
        m,
        c"merge",
        c"merge([(name, table_json)]) -> table_json: graspsynth merge.",
        &["tables"],
        |py, a| merge(py, a.req(0)?),
    )?;
    add(
        m,
        c"table_text",
        c"table_text(json) -> table_json: the CLI's text of a table.",
        &["json"],
        |py, a| table_text(py, a.req(0)?),
    )?;
    add(
        m,
        c"read_table",
        c"read_table(path) -> table_json: read a table.json.",
        &["path"],
        |py, a| read_table(py, a.req(0)?),
    )?;
    add(
        m,
        c"write_table",
        c"write_table(json, dir): write table.json and table.csv atomically.",
        &["json", "dir"],
        |py, a| write_table(py, a.req(0)?, a.req(1)?),
    )?;
    add(
        m,
        c"inspect",
        c"inspect(urdf, hand=None, q=None, gravity=(0, 0, -9.81), package_path=()) -> report_json.",
        &["urdf", "hand", "q", "gravity", "package_path"],
        |py, a| {
            inspect(
                py,
                a.req(0)?,
                a.opt(1)?,
                a.opt(2)?,
                a.opt(3)?.unwrap_or([0.0, 0.0, -9.81]),
                a.opt(4)?.unwrap_or_default(),
            )
        },
    )?;
    add(
        m,
        c"batch_plan",
        c"batch_plan(manifest, out=None) -> json: a batch's directory and pairs.",
        &["manifest", "out"],
        |py, a| batch_plan(py, a.req(0)?, a.opt(1)?),
    )?;
    add(
        m,
        c"batch_pair",
        c"batch_pair(manifest, i, out=None, threads=None, force=False) -> row_json.",
        &["manifest", "i", "out", "threads", "force"],
        |py, a| {
            batch_pair(
                py,
                a.req(0)?,
                a.req(1)?,
                a.opt(2)?,
                a.opt(3)?,
                a.opt(4)?.unwrap_or(false),
            )
        },
    )?;
    add(
        m,
        c"batch_index",
        c"batch_index(manifest, rows_json, out=None) -> index_json: write the index.",
        &["manifest", "rows", "out"],
        |py, a| batch_index(py, a.req(0)?, a.req(1)?, a.opt(2)?),
    )?;
    add(
        m,
        c"batch",
        c"batch(manifest, out=None, threads=None, progress=False, force=False) -> index_json.",
        &["manifest", "out", "threads", "progress", "force"],
        |py, a| {
            batch(
                py,
                a.req(0)?,
                a.opt(1)?,
                a.opt(2)?,
                a.opt(3)?.unwrap_or(false),
                a.opt(4)?.unwrap_or(false),
            )
        },
    )?;
    Ok(())
}

/// The module's entry point (`import graspsynth._native`): single-phase
/// initialisation of the C API (the module holds no per-interpreter state).
///
/// # Safety
/// Called by the Python interpreter, once, with the GIL held.
#[no_mangle]
pub unsafe extern "C" fn PyInit__native() -> *mut ffi::PyObject {
    // SAFETY: the interpreter calls module initialisation with the GIL.
    let py = unsafe { Python::assume_attached() };
    let made = std::panic::catch_unwind(|| -> PyResult<*mut ffi::PyObject> {
        // The definition lives as long as the module (the process): leaked.
        let def = Box::into_raw(Box::new(ffi::PyModuleDef {
            m_base: ffi::PyModuleDef_HEAD_INIT,
            m_name: c"graspsynth._native".as_ptr(),
            m_doc: c"The Rust side of the graspsynth package (strings in, strings out).".as_ptr(),
            m_size: -1,
            m_methods: std::ptr::null_mut(),
            m_slots: std::ptr::null_mut(),
            m_traverse: None,
            m_clear: None,
            m_free: None,
        }));
        // SAFETY: `def` is a valid definition for the process's lifetime.
        let m = unsafe { Bound::from_owned_ptr_or_err(py, ffi::PyModule_Create(def))? };
        let m = m.cast_into::<PyModule>()?;
        init(&m)?;
        Ok(m.into_ptr())
    });
    let err = match made {
        Ok(Ok(p)) => return p,
        Ok(Err(e)) => e,
        Err(_) => PyRuntimeError::new_err("graspsynth._native: panic during initialisation"),
    };
    err.restore(py);
    std::ptr::null_mut()
}
