//! `soot_dem`: the soot-dem crates from Python. Every function calls the
//! library the `soot` command calls, with the same defaults and the same
//! messages; this crate only converts: numpy arrays and Python values in,
//! numpy arrays, dicts (or pandas DataFrames) out, and library errors into
//! Python exceptions (`ValueError` for bad parameters and file contents,
//! `OSError` for files that cannot be read or written, `RuntimeError` for a
//! run stopped by its guard). Scenes run with the GIL released, in a thread
//! of their own; Ctrl-C (KeyboardInterrupt) pauses them with a checkpoint,
//! as it does in the shell.

use analysis::io::{Columns, ReadErrorKind, ReadOptions, Scale};
use nalgebra::Vector3;
use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use scenes::runner::{Recipe, SceneConfig};
use scenes::{RunOptions, RunReport, SceneError, Stop};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

mod study;

type Vec3 = Vector3<f64>;

/// A library error as the Python exception of its kind.
fn scene_err(e: SceneError) -> PyErr {
    match e {
        SceneError::Input(m) => PyValueError::new_err(m),
        SceneError::Io(m) => PyOSError::new_err(m),
        SceneError::Runtime(m) => PyRuntimeError::new_err(m),
    }
}

/// A reader error: the file system's (`OSError`) or the content's (`ValueError`).
fn read_err(e: analysis::io::ReadError) -> PyErr {
    match e.kind {
        ReadErrorKind::Io(_) | ReadErrorKind::TooLarge { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A generator error naming the parameter.
fn gen_err(e: fractal_gen::GenError) -> PyErr {
    match e {
        fractal_gen::GenError::NoPlacement { .. } => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// `aggregate` as spheres: an (N, 4) float64 array of x, y, z, r in
/// metres, finite, with positive radii; errors name `name`.
fn spheres(name: &str, a: &Bound<'_, PyAny>) -> PyResult<(Vec<Vec3>, Vec<f64>)> {
    let arr = a.cast::<PyUntypedArray>().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name}: expected a numpy array of shape (N, 4) (x, y, z, r in metres), got {}",
            a.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        ))
    })?;
    let shape = arr.shape().to_vec();
    if arr.ndim() != 2 || shape[1] != 4 || shape[0] == 0 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected shape (N, 4) with N >= 1 (x, y, z, r in metres), got {shape:?}"
        )));
    }
    let f64_type = numpy::dtype::<f64>(a.py());
    if !arr.dtype().is_equiv_to(&f64_type) {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected dtype float64, got {} (convert with .astype(float))",
            arr.dtype()
        )));
    }
    let arr = a.cast::<PyArray2<f64>>()?.readonly();
    let v = arr.as_array();
    let (mut pos, mut radii) = (Vec::with_capacity(shape[0]), Vec::with_capacity(shape[0]));
    for (i, row) in v.rows().into_iter().enumerate() {
        for (k, c) in ["x", "y", "z", "r"].iter().enumerate() {
            if !row[k].is_finite() {
                return Err(PyValueError::new_err(format!(
                    "{name}: row {i}, column {c} is {} (every value must be finite)",
                    row[k]
                )));
            }
        }
        if row[3] <= 0.0 {
            return Err(PyValueError::new_err(format!(
                "{name}: row {i}: radius {} is not positive",
                row[3]
            )));
        }
        pos.push(Vec3::new(row[0], row[1], row[2]));
        radii.push(row[3]);
    }
    Ok((pos, radii))
}

/// Spheres as an (N, 4) float64 array.
fn array<'py>(py: Python<'py>, pos: &[Vec3], radii: &[f64]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = pos
        .iter()
        .zip(radii)
        .flat_map(|(p, r)| [p.x, p.y, p.z, *r])
        .collect();
    PyArray1::from_vec(py, flat).reshape([pos.len(), 4])
}

/// A 1-D float64 array argument, finite; errors name `name`.
fn vector(name: &str, a: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let arr = a.cast::<PyUntypedArray>().map_err(|_| {
        PyTypeError::new_err(format!("{name}: expected a 1-D numpy array of float64"))
    })?;
    if arr.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected a 1-D array, got shape {:?}",
            arr.shape()
        )));
    }
    if !arr.dtype().is_equiv_to(&numpy::dtype::<f64>(a.py())) {
        return Err(PyTypeError::new_err(format!(
            "{name}: expected dtype float64, got {} (convert with .astype(float))",
            arr.dtype()
        )));
    }
    let v = a.cast::<PyArray1<f64>>()?.readonly().as_array().to_vec();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}] is {} (must be finite)",
            v[i]
        )));
    }
    Ok(v)
}

/// The reader's options from the Python names.
fn read_options(columns: &str, units: &str, radius: f64) -> PyResult<ReadOptions> {
    let columns = match columns {
        "auto" => Columns::Auto,
        "xyzr" => Columns::Xyzr,
        "rxyz" => Columns::Rxyz,
        other => {
            return Err(PyValueError::new_err(format!(
                "columns = {other:?}: expected \"auto\", \"xyzr\" or \"rxyz\""
            )))
        }
    };
    let scale = match units {
        "auto" => Scale::Auto,
        "m" | "metres" | "meters" => Scale::Metres,
        "nm" | "nanometres" | "nanometers" => Scale::Nanometres,
        "radius" => Scale::Radius,
        other => {
            return Err(PyValueError::new_err(format!(
                "units = {other:?}: expected \"auto\", \"m\", \"nm\" or \"radius\""
            )))
        }
    };
    if !(radius.is_finite() && radius > 0.0) {
        return Err(PyValueError::new_err(format!(
            "radius = {radius}: must be a positive length in metres"
        )));
    }
    Ok(ReadOptions {
        columns,
        scale,
        primary_radius: radius,
    })
}

/// A path argument (str or os.PathLike).
fn path_of(a: &Bound<'_, PyAny>) -> Option<PathBuf> {
    a.extract::<PathBuf>().ok()
}

/// JSON as Python values.
fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Generate fractal aggregates by tunable cluster-cluster aggregation
/// (paper Eq. 24, held at every merge), as `soot generate` does: an
/// (N, 4) float64 array of x, y, z, r in metres, centred on the centre of
/// mass; with `count`, a list of `count` arrays, aggregate i seeded from
/// `seed` and i (the files of `soot generate --count`).
#[pyfunction]
#[pyo3(signature = (n, df=1.8, kf=1.4, seed=0, radius=14e-9, sigma_g=None, count=None))]
#[allow(clippy::too_many_arguments)]
fn generate<'py>(
    py: Python<'py>,
    n: i64,
    df: f64,
    kf: f64,
    seed: u64,
    radius: f64,
    sigma_g: Option<f64>,
    count: Option<i64>,
) -> PyResult<Bound<'py, PyAny>> {
    if n < 1 {
        return Err(PyValueError::new_err(format!(
            "n: must be at least 1, got {n}"
        )));
    }
    let mut base = fractal_gen::Params::new(n as usize, df, kf)
        .with_seed(seed)
        .with_radius(radius);
    if let Some(s) = sigma_g {
        base = base.with_lognormal(s);
    }
    base.validate().map_err(gen_err)?;
    let Some(count) = count else {
        let agg = py
            .detach(|| fractal_gen::generate(&base))
            .map_err(gen_err)?;
        return Ok(array(py, &agg.positions, &agg.radii)?.into_any());
    };
    if !(1..=1_000_000).contains(&count) {
        return Err(PyValueError::new_err(format!(
            "count: must be 1 to 1000000, got {count}"
        )));
    }
    use rayon::prelude::*;
    // Each aggregate's seed depends only on `seed` and its index, so the
    // arrays do not depend on the threads.
    let aggs: Vec<_> = py.detach(|| {
        (0..count as u64)
            .into_par_iter()
            .map(|i| fractal_gen::generate(&fractal_gen::batch_params(&base, i)))
            .collect()
    });
    let list = PyList::empty(py);
    for a in aggs {
        let a = a.map_err(gen_err)?;
        list.append(array(py, &a.positions, &a.radii)?)?;
    }
    Ok(list.into_any())
}

/// Read an aggregate file (CSV `x,y,z,r`, whitespace columns `x y z r` or
/// `r x y z`, legacy VTK) as an (N, 4) float64 array in metres. `columns`:
/// "auto", "xyzr" or "rxyz"; `units`: "auto", "m", "nm" or "radius" (units
/// of `radius`, m).
#[pyfunction]
#[pyo3(signature = (path, columns="auto", units="auto", radius=14e-9))]
fn read_aggregate<'py>(
    py: Python<'py>,
    path: PathBuf,
    columns: &str,
    units: &str,
    radius: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let opts = read_options(columns, units, radius)?;
    let a = analysis::io::read_aggregate(&path, &opts).map_err(read_err)?;
    array(py, &a.positions, &a.radii)
}

/// Write an (N, 4) array of x, y, z, r in metres as `format` "csv" (the
/// bytes `soot generate` writes) or "vtk" (legacy polydata), atomically.
#[pyfunction]
#[pyo3(signature = (path, aggregate, format="csv"))]
fn write_aggregate(path: PathBuf, aggregate: &Bound<'_, PyAny>, format: &str) -> PyResult<()> {
    let (pos, radii) = spheres("aggregate", aggregate)?;
    let text = match format {
        "csv" => analysis::io::write_csv(&pos, &radii),
        "vtk" => analysis::io::write_vtk(&pos, &radii, &[], "soot_dem.write_aggregate (metres)"),
        other => {
            return Err(PyValueError::new_err(format!(
                "format = {other:?}: expected \"csv\" or \"vtk\""
            )))
        }
    };
    scenes::files::write_atomic(&path, text.as_bytes()).map_err(scene_err)
}

/// Coordination number (Eq. 26), radius of gyration, 3D and 2D convexity,
/// fractal prefactor and dimension of an aggregate: the dict `soot analyze
/// --json` prints (undefined quantities are None). `aggregate`: an (N, 4)
/// array, a path, or a list of them (then a list of dicts).
#[pyfunction]
#[pyo3(signature = (aggregate, neighbor_gap=0.01, df=1.8, columns="auto", units="auto", radius=14e-9))]
fn analyze<'py>(
    py: Python<'py>,
    aggregate: &Bound<'py, PyAny>,
    neighbor_gap: f64,
    df: f64,
    columns: &str,
    units: &str,
    radius: f64,
) -> PyResult<Bound<'py, PyAny>> {
    if !(neighbor_gap.is_finite() && neighbor_gap >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "neighbor_gap = {neighbor_gap}: must be a non-negative fraction of the diameter"
        )));
    }
    if !(df.is_finite() && df > 0.0) {
        return Err(PyValueError::new_err(format!(
            "df = {df}: must be positive"
        )));
    }
    let read = read_options(columns, units, radius)?;
    let opts = analysis::AnalysisOptions {
        gap_fraction: neighbor_gap,
        fractal_dimension: df,
        primary_radius: None,
    };
    let one = |a: &Bound<'py, PyAny>, name: &str| -> PyResult<Bound<'py, PyAny>> {
        let (pos, radii) = match path_of(a).filter(|_| !a.is_instance_of::<PyUntypedArray>()) {
            Some(p) => {
                let r = analysis::io::read_aggregate(&p, &read).map_err(read_err)?;
                (r.positions, r.radii)
            }
            None => spheres(name, a)?,
        };
        let m = py
            .detach(|| analysis::analyze(&pos, &radii, &opts))
            .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?;
        to_py(py, &scenes::analyze::metrics_json(&m))
    };
    if let Ok(list) = aggregate.cast::<PyList>() {
        let out = PyList::empty(py);
        for (k, a) in list.iter().enumerate() {
            out.append(one(&a, &format!("aggregate[{k}]"))?)?;
        }
        return Ok(out.into_any());
    }
    one(aggregate, "aggregate")
}

/// The AFM cantilever filter (paper Appendix A.1, Eq. 30, discretised
/// exactly for a force held over each interval): the apparent force at the
/// times `t` (s) of the force `force` (N), starting settled at `force[0]`.
#[pyfunction]
fn afm_filter<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    force: &Bound<'py, PyAny>,
    omega0: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (t, f) = (vector("t", t)?, vector("force", force)?);
    if t.len() != f.len() {
        return Err(PyValueError::new_err(format!(
            "t and force: lengths {} and {} differ",
            t.len(),
            f.len()
        )));
    }
    if let Some(k) = t.windows(2).position(|w| w[1] < w[0]) {
        return Err(PyValueError::new_err(format!(
            "t[{}] = {:e} is before t[{k}] = {:e}: times must not decrease",
            k + 1,
            t[k + 1],
            t[k]
        )));
    }
    if !(omega0.is_finite() && omega0 > 0.0) {
        return Err(PyValueError::new_err(format!(
            "omega0 = {omega0}: must be a positive angular frequency, rad/s"
        )));
    }
    Ok(PyArray1::from_vec(py, analysis::afm_filter(&t, &f, omega0)))
}

/// Notes said by a run, kept for the result.
#[derive(Default)]
struct Notes(Mutex<Vec<String>>);

impl scenes::Monitor for Notes {
    fn note(&self, text: &str) {
        self.0.lock().expect("notes").push(text.to_string());
    }
}

/// A CSV of numbers as a dict of float64 columns, or a pandas DataFrame
/// when pandas is installed.
fn table<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyAny>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for line in lines {
        for (c, cell) in cols.iter_mut().zip(line.split(',')) {
            c.push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    let d = PyDict::new(py);
    for (name, c) in header.iter().zip(cols) {
        d.set_item(name, PyArray1::from_vec(py, c))?;
    }
    match py.import("pandas") {
        Ok(pd) => pd.getattr("DataFrame")?.call1((d,)),
        Err(_) => Ok(d.into_any()),
    }
}

/// Run `f` (a scene or a study) on a thread of its own with the GIL
/// released, while this thread answers signals: Ctrl-C asks the run to pause
/// (it writes its checkpoint) and is raised as KeyboardInterrupt, with the
/// message `paused` gives, once it has.
fn run_detached<T: Send + 'static>(
    py: Python<'_>,
    pause: &scenes::PauseFlag,
    f: impl FnOnce() -> Result<T, SceneError> + Send + 'static,
    paused: impl Fn(&T) -> Option<String>,
) -> PyResult<T> {
    let handle = std::thread::spawn(f);
    let mut interrupt: Option<PyErr> = None;
    while !handle.is_finished() {
        py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
        if let Err(e) = py.check_signals() {
            pause.request();
            interrupt.get_or_insert(e);
        }
    }
    let result = handle
        .join()
        .map_err(|_| PyRuntimeError::new_err("the run panicked (a bug: please report it)"))?;
    let report = result.map_err(scene_err)?;
    if let Some(e) = interrupt {
        return Err(match paused(&report) {
            Some(message) => PyKeyboardInterrupt::new_err(message),
            None => e,
        });
    }
    Ok(report)
}

/// The KeyboardInterrupt message of a run that a Ctrl-C paused.
fn run_paused(r: &RunReport) -> Option<String> {
    (r.stop == Stop::Interrupted).then(|| {
        format!(
            "paused at step {}: its checkpoint is in {}; continue with soot_dem.resume({:?})",
            r.step,
            r.dir.display(),
            r.dir.display().to_string()
        )
    })
}

/// The options of a run or study started from Python: its notes kept for
/// the result, a pause flag for Ctrl-C.
fn options(force: bool, max_steps: Option<u64>) -> (RunOptions, Arc<Notes>) {
    let notes = Arc::new(Notes::default());
    let opts = RunOptions {
        force,
        max_steps,
        log: true,
        monitor: notes.clone(),
        pause: scenes::PauseFlag::new(),
        member: false,
    };
    (opts, notes)
}

/// The result of a run as a dict: its directory, scene, stop reason and
/// message, `summary` (summary.json), `timeseries` (timeseries.csv) and,
/// for an indentation, `force_curve` (force_curve.csv); `notes` the run said.
fn result<'py>(
    py: Python<'py>,
    scene: &str,
    r: &RunReport,
    notes: &Notes,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dir", r.dir.display().to_string())?;
    d.set_item("scene", scene)?;
    d.set_item("stop", r.stop.reason())?;
    d.set_item("message", &r.message)?;
    d.set_item("summary", to_py(py, &r.summary)?)?;
    let ts = r.dir.join("timeseries.csv");
    if ts.is_file() {
        d.set_item("timeseries", table(py, &ts)?)?;
    }
    let fc = r.dir.join("force_curve.csv");
    if fc.is_file() {
        d.set_item("force_curve", table(py, &fc)?)?;
    }
    d.set_item("notes", notes.0.lock().expect("notes").clone())?;
    Ok(d)
}

/// Run the scene `R` on `cfg` into `out` (or a new `runs/STEM-NNN`), an
/// array `aggregate` written there first as `input.csv` and set by `set_file`.
#[allow(clippy::too_many_arguments)]
fn run_scene<'py, R: Recipe>(
    py: Python<'py>,
    mut cfg: R::Config,
    aggregate: Option<(Vec<Vec3>, Vec<f64>)>,
    set_file: impl FnOnce(&mut R::Config, PathBuf),
    out: Option<PathBuf>,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let stem = R::dir_stem(&cfg, None);
    let (dir, created) = match out {
        Some(d) => {
            scenes::files::check_new_dir(&d).map_err(scene_err)?;
            let existed = d.exists();
            (d, !existed)
        }
        None => (
            scenes::files::new_numbered_dir(Path::new("runs"), &stem).map_err(scene_err)?,
            true,
        ),
    };
    let mut input_file = None;
    if let Some((pos, radii)) = aggregate {
        std::fs::create_dir_all(&dir)
            .map_err(|e| PyOSError::new_err(format!("cannot create {}: {e}", dir.display())))?;
        let file = dir.join("input.csv");
        scenes::files::write_atomic(&file, analysis::io::write_csv(&pos, &radii).as_bytes())
            .map_err(scene_err)?;
        set_file(&mut cfg, file.clone());
        input_file = Some(file);
    }
    let (opts, notes) = options(force, max_steps);
    let pause = opts.pause.clone();
    let d = dir.clone();
    let report = run_detached(py, &pause, move || R::launch(cfg, &d, &opts), run_paused);
    // A refused start leaves nothing behind: not the input written for it,
    // nor a folder made for it.
    if matches!(&report, Err(e) if e.is_instance_of::<PyValueError>(py) || e.is_instance_of::<PyOSError>(py))
    {
        if let Some(f) = input_file {
            let _ = std::fs::remove_file(f);
        }
        if created {
            let _ = std::fs::remove_dir(&dir);
        }
    }
    result(py, R::NAME, &report?, &notes)
}

/// The configuration file `config` (if any) parsed by `parse` over the defaults.
fn config_file<C: Default>(
    config: Option<PathBuf>,
    parse: scenes::config::Parse<C>,
) -> PyResult<(C, scenes::config::FileExtras)> {
    let Some(path) = config else {
        return Ok((C::default(), Default::default()));
    };
    let text = std::fs::read_to_string(&path)
        .map_err(|e| PyOSError::new_err(format!("cannot read {}: {e}", path.display())))?;
    parse(&text, &path).map_err(PyValueError::new_err)
}

/// The aggregate argument of a scene: None (generated), a path, or an array.
enum Input {
    None,
    File(PathBuf),
    Array(Vec<Vec3>, Vec<f64>),
}

impl Input {
    /// The aggregate file the configuration names: the file itself, or the
    /// `input.csv` an array is written to in the run directory.
    fn config_path(&self) -> Option<PathBuf> {
        match self {
            Input::File(p) => Some(p.clone()),
            Input::Array(..) => Some(PathBuf::from("input.csv")),
            Input::None => None,
        }
    }

    /// The positions and radii of an array input.
    fn into_array(self) -> Option<(Vec<Vec3>, Vec<f64>)> {
        match self {
            Input::Array(p, r) => Some((p, r)),
            _ => None,
        }
    }
}

fn input(aggregate: Option<&Bound<'_, PyAny>>) -> PyResult<Input> {
    let Some(a) = aggregate.filter(|a| !a.is_none()) else {
        return Ok(Input::None);
    };
    if !a.is_instance_of::<PyUntypedArray>() {
        if let Some(p) = path_of(a) {
            return Ok(Input::File(p));
        }
    }
    let (pos, radii) = spheres("aggregate", a)?;
    Ok(Input::Array(pos, radii))
}

fn invalid(e: String) -> PyErr {
    PyValueError::new_err(format!("invalid configuration: {e}"))
}

/// The restructuring scene (paper section 3.2), as `soot restructure` runs
/// it: `aggregate` (an (N, 4) array, a path, or None for one generated from
/// `n`, `df`, `kf` and `seed`), `config` a TOML file, the other arguments
/// its flags. Returns the run's dict (see the package's docs).
#[pyfunction]
#[pyo3(signature = (aggregate=None, *, config=None, out=None, seed=None, necking=None, dt=None, duration=None, psi=None, n=None, df=None, kf=None, jitter=None, slow_every=None, samples=None, vtk_every=None, checkpoint_every=None, plot=false, until_steady=false, force=false, max_steps=None))]
#[allow(clippy::too_many_arguments)]
fn restructure<'py>(
    py: Python<'py>,
    aggregate: Option<&Bound<'py, PyAny>>,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    necking: Option<f64>,
    dt: Option<f64>,
    duration: Option<f64>,
    psi: Option<f64>,
    n: Option<usize>,
    df: Option<f64>,
    kf: Option<f64>,
    jitter: Option<f64>,
    slow_every: Option<u32>,
    samples: Option<u64>,
    vtk_every: Option<u64>,
    checkpoint_every: Option<u64>,
    plot: bool,
    until_steady: bool,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    use scenes::restructure::{Config, Overrides, Restructure};
    let input = input(aggregate)?;
    let (mut cfg, extras) = config_file::<Config>(config.clone(), scenes::restructure::parse_toml)?;
    if let (Some(list), None) = (&extras.necking_choices, necking) {
        let list: Vec<String> = list.iter().map(|v| v.to_string()).collect();
        return Err(PyValueError::new_err(format!(
            "{}: restructuring.necking lists the fractions of a study ({}): choose one with necking=",
            config.unwrap_or_default().display(),
            list.join(", ")
        )));
    }
    cfg.apply(&Overrides {
        necking,
        dt,
        duration,
        psi,
        seed,
        jitter,
        slow_every,
        n,
        df,
        kf,
        aggregate: input.config_path(),
        samples,
        vtk_every,
        checkpoint_every,
        plot,
        until_steady,
    });
    let cfg = cfg.resolve().map_err(invalid)?;
    let array = input.into_array();
    run_scene::<Restructure>(
        py,
        cfg,
        array,
        |c, f| c.aggregate.file = Some(f),
        out,
        force,
        max_steps,
    )
}

/// The deposition scene (paper section 3.1.1), as `soot deposit` runs it.
#[pyfunction]
#[pyo3(signature = (aggregate=None, *, config=None, out=None, seed=None, dt=None, duration=None, velocity=None, gap=None, orientation=None, integrator=None, n=None, df=None, kf=None, samples=None, vtk_every=None, checkpoint_every=None, plot=false, until_steady=false, force=false, max_steps=None))]
#[allow(clippy::too_many_arguments)]
fn deposit<'py>(
    py: Python<'py>,
    aggregate: Option<&Bound<'py, PyAny>>,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    dt: Option<f64>,
    duration: Option<f64>,
    velocity: Option<f64>,
    gap: Option<f64>,
    orientation: Option<&str>,
    integrator: Option<&str>,
    n: Option<usize>,
    df: Option<f64>,
    kf: Option<f64>,
    samples: Option<u64>,
    vtk_every: Option<u64>,
    checkpoint_every: Option<u64>,
    plot: bool,
    until_steady: bool,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    use scenes::deposit::{Config, Deposit, Orientation, Overrides};
    let input = input(aggregate)?;
    let (mut cfg, _) = config_file::<Config>(config, scenes::deposit::parse_toml)?;
    let orientation = match orientation {
        None => None,
        Some("asis") => Some(Orientation::Asis),
        Some("random") => Some(Orientation::Random),
        Some(o) => {
            return Err(PyValueError::new_err(format!(
                "orientation = {o:?}: expected \"asis\" or \"random\""
            )))
        }
    };
    cfg.apply(&Overrides {
        dt,
        duration,
        seed,
        approach_velocity: velocity,
        gap,
        orientation,
        integrator: integrator.map(integrator_cfg).transpose()?,
        n,
        df,
        kf,
        aggregate: input.config_path(),
        samples,
        vtk_every,
        checkpoint_every,
        plot,
        until_steady,
    });
    let cfg = cfg.resolve().map_err(invalid)?;
    let array = input.into_array();
    run_scene::<Deposit>(
        py,
        cfg,
        array,
        |c, f| c.aggregate.file = Some(f),
        out,
        force,
        max_steps,
    )
}

/// `integrator=` as the configuration's.
fn integrator_cfg(name: &str) -> PyResult<scenes::deposit::IntegratorCfg> {
    match name {
        "semi-implicit-euler" => Ok(scenes::deposit::IntegratorCfg::SemiImplicitEuler),
        "velocity-verlet" => Ok(scenes::deposit::IntegratorCfg::VelocityVerlet),
        other => Err(PyValueError::new_err(format!(
            "integrator = {other:?}: expected \"semi-implicit-euler\" or \"velocity-verlet\""
        ))),
    }
}

/// The indentation scene (paper section 3.1.2), as `soot indent` runs it:
/// `aggregate` a deposited aggregate (array or path), or `deposited` a
/// deposition's directory, or neither (the default aggregate is deposited first).
#[pyfunction]
#[pyo3(signature = (aggregate=None, *, deposited=None, config=None, out=None, seed=None, dt=None, duration=None, necking=None, tip_particle=None, hamaker_particle=None, hamaker_tip=None, integrator=None, n=None, df=None, kf=None, force_samples=None, samples=None, vtk_every=None, checkpoint_every=None, plot=false, force=false, max_steps=None))]
#[allow(clippy::too_many_arguments)]
fn indent<'py>(
    py: Python<'py>,
    aggregate: Option<&Bound<'py, PyAny>>,
    deposited: Option<PathBuf>,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    seed: Option<u64>,
    dt: Option<f64>,
    duration: Option<f64>,
    necking: Option<f64>,
    tip_particle: Option<usize>,
    hamaker_particle: Option<f64>,
    hamaker_tip: Option<f64>,
    integrator: Option<&str>,
    n: Option<usize>,
    df: Option<f64>,
    kf: Option<f64>,
    force_samples: Option<u64>,
    samples: Option<u64>,
    vtk_every: Option<u64>,
    checkpoint_every: Option<u64>,
    plot: bool,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    use scenes::indent::{Config, Indent, Overrides};
    let input = input(aggregate)?;
    if deposited.is_some() && !matches!(input, Input::None) {
        return Err(PyValueError::new_err(
            "aggregate and deposited both name the aggregate: give one",
        ));
    }
    let (mut cfg, _) = config_file::<Config>(config, scenes::indent::parse_toml)?;
    cfg.apply(&Overrides {
        dt,
        duration,
        necking,
        seed,
        deposited,
        tip_particle,
        hamaker_particle,
        hamaker_tip,
        integrator: integrator.map(integrator_cfg).transpose()?,
        n,
        df,
        kf,
        aggregate: input.config_path(),
        force_samples,
        samples,
        vtk_every,
        checkpoint_every,
        plot,
    });
    let cfg = cfg.resolve().map_err(invalid)?;
    let array = input.into_array();
    run_scene::<Indent>(
        py,
        cfg,
        array,
        |c, f| c.aggregate.file = Some(f),
        out,
        force,
        max_steps,
    )
}

/// Continue the paused run or study in `dir` (any scene), as `soot SCENE
/// --resume DIR`.
#[pyfunction]
#[pyo3(signature = (dir, *, force=false, max_steps=None))]
fn resume<'py>(
    py: Python<'py>,
    dir: PathBuf,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    if scenes::study::is_study(&dir) {
        return study::resume(py, dir, force, max_steps);
    }
    let text = std::fs::read_to_string(dir.join("config.toml")).map_err(|e| {
        PyOSError::new_err(format!(
            "{}: no run to resume there (config.toml: {e})",
            dir.display()
        ))
    })?;
    let first = text.lines().find(|l| l.starts_with('[')).unwrap_or("");
    match first {
        "[restructuring]" => {
            resume_scene::<scenes::restructure::Restructure>(py, dir, force, max_steps)
        }
        "[deposition]" => resume_scene::<scenes::deposit::Deposit>(py, dir, force, max_steps),
        "[indentation]" => resume_scene::<scenes::indent::Indent>(py, dir, force, max_steps),
        _ => Err(PyValueError::new_err(format!(
            "{}: config.toml is not a run's configuration",
            dir.display()
        ))),
    }
}

fn resume_scene<'py, R: Recipe>(
    py: Python<'py>,
    dir: PathBuf,
    force: bool,
    max_steps: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (opts, notes) = options(force, max_steps);
    let pause = opts.pause.clone();
    let d = dir.clone();
    let report = run_detached(py, &pause, move || R::relaunch(&d, &opts), run_paused)?;
    result(py, R::NAME, &report, &notes)
}

/// The print form of a scene's resolved default configuration (what
/// `soot SCENE --print-config` prints), for editing into a config file.
#[pyfunction]
fn default_config(scene: &str) -> PyResult<String> {
    match scene {
        "restructure" => Ok(scenes::restructure::Config::default().to_toml()),
        "deposit" => Ok(SceneConfig::to_toml(&scenes::deposit::Config::default())),
        "indent" => Ok(SceneConfig::to_toml(&scenes::indent::Config::default())),
        other => Err(PyValueError::new_err(format!(
            "scene = {other:?}: expected \"restructure\", \"deposit\" or \"indent\""
        ))),
    }
}

/// The soot-dem crates from Python (see the function docs).
#[pymodule]
fn soot_dem(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(read_aggregate, m)?)?;
    m.add_function(wrap_pyfunction!(write_aggregate, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(afm_filter, m)?)?;
    m.add_function(wrap_pyfunction!(restructure, m)?)?;
    m.add_function(wrap_pyfunction!(deposit, m)?)?;
    m.add_function(wrap_pyfunction!(indent, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(study::study, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
