//! `soot_dem.study`: a study (`soot restructure --study NAME`) from Python,
//! its results as the dict of its files.

use crate::{config_file, invalid, options, run_detached, scene_err, to_py, Notes};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use scenes::ensemble::Part;
use scenes::study::StudyReport;
use std::path::{Path, PathBuf};

/// A study as `soot restructure --study NAME` runs it: `name` ("figure8"),
/// `config` a TOML file (its `[study]` section sets the fractions, seeds and
/// settings), `seeds` each fraction's seeds, `jobs` the threads (default:
/// every core), the other arguments the base configuration's flags. Returns
/// the study's dict: `dir`, `summary` (study.json), `members` (study.csv),
/// `figure` (figure8.png's path), `notes`.
#[pyfunction]
#[pyo3(signature = (name="figure8", *, config=None, out=None, seeds=None, paper_settings=false, n=None, df=None, kf=None, duration=None, psi=None, jitter=None, samples=None, checkpoint_every=None, jobs=None, force=false, max_steps=None))]
#[allow(clippy::too_many_arguments)]
pub fn study<'py>(
    py: Python<'py>,
    name: &str,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    seeds: Option<&str>,
    paper_settings: bool,
    n: Option<usize>,
    df: Option<f64>,
    kf: Option<f64>,
    duration: Option<f64>,
    psi: Option<f64>,
    jitter: Option<f64>,
    samples: Option<u64>,
    checkpoint_every: Option<u64>,
    jobs: Option<usize>,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    use scenes::restructure::{Config, Overrides};
    let (mut base, extras) = config_file::<Config>(config, scenes::restructure::parse_toml)?;
    let study = scenes::study::assemble(name, extras, seeds, paper_settings).map_err(scene_err)?;
    base.apply(&Overrides {
        n,
        df,
        kf,
        duration,
        psi,
        jitter,
        samples,
        checkpoint_every,
        ..Overrides::default()
    });
    let base = base.resolve().map_err(invalid)?;
    // Refuse a bad study before a folder is made for it.
    study.check().map_err(scene_err)?;
    let jobs = threads(jobs)?;
    let out = match out {
        Some(d) => d,
        None => {
            scenes::files::new_numbered_dir(Path::new("runs"), &format!("study-{}", study.name))
                .map_err(scene_err)?
        }
    };
    let (opts, notes) = options(force, max_steps);
    let pause = opts.pause.clone();
    let report = run_detached(
        py,
        &pause,
        move || scenes::study::run(study, base, &out, Part::WHOLE, jobs, &opts),
        paused,
    )?;
    result(py, &report, &notes)
}

/// Continue the study in `dir` (`soot_dem.resume` of a study).
pub fn resume<'py>(
    py: Python<'py>,
    dir: PathBuf,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let jobs = threads(None)?;
    let (opts, notes) = options(force, max_steps);
    let pause = opts.pause.clone();
    let report = run_detached(
        py,
        &pause,
        move || scenes::study::resume(&dir, jobs, &opts),
        paused,
    )?;
    result(py, &report, &notes)
}

fn threads(jobs: Option<usize>) -> PyResult<usize> {
    match jobs {
        Some(0) => Err(PyValueError::new_err("jobs = 0: at least one thread")),
        Some(j) => Ok(j),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// The KeyboardInterrupt message of a study that a Ctrl-C paused.
fn paused(r: &StudyReport) -> Option<String> {
    r.fractions.iter().any(|(_, e)| e.interrupted).then(|| {
        format!(
            "paused: the running members wrote their checkpoints in {}; continue with soot_dem.resume({:?})",
            r.dir.display(),
            r.dir.display().to_string()
        )
    })
}

fn result<'py>(py: Python<'py>, r: &StudyReport, notes: &Notes) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dir", r.dir.display().to_string())?;
    let path = r.dir.join("study.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    d.set_item("summary", to_py(py, &json)?)?;
    d.set_item("members", frame(py, &r.dir.join("study.csv"))?)?;
    d.set_item("figure", r.dir.join("figure8.png").display().to_string())?;
    d.set_item("notes", notes.0.lock().expect("notes").clone())?;
    Ok(d)
}

/// A CSV with text columns: a pandas DataFrame when pandas is installed,
/// else a dict of lists (numbers as floats, the rest as strings).
fn frame<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(pd) = py.import("pandas") {
        return pd.getattr("read_csv")?.call1((path.display().to_string(),));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let cols: Vec<Bound<'py, PyList>> = header.iter().map(|_| PyList::empty(py)).collect();
    for line in lines {
        for (c, cell) in cols.iter().zip(line.split(',')) {
            match cell.parse::<f64>() {
                Ok(v) => c.append(v)?,
                Err(_) => c.append(cell)?,
            }
        }
    }
    let d = PyDict::new(py);
    for (name, c) in header.iter().zip(cols) {
        d.set_item(name, c)?;
    }
    Ok(d.into_any())
}
