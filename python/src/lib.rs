//! `atiim._atiim`: the compiled half of the Python package `atiim`.
//!
//! A thin layer over the `atiim` crate, with no model code of its own: maps are
//! read by `atiim::io::tekscan`, one evaluation is `atiim::simulate::run` (what
//! `atiim simulate` runs), a fit is `atiim::calibrate::fit::fit_experiment` (what
//! `atiim fit` runs) and the other commands run in-process through
//! `atiim::cli::run_args`. Records cross as Python objects made from the crate's
//! serde records (pythonize), so a float arrives bit for bit; cell fields and
//! pressure grids as numpy arrays. The pure-Python half (`python/atiim/__init__.py`)
//! makes data frames and result objects of them.
//!
//! Every error becomes `atiim.AtiimError` (a `ValueError`) with the CLI's message
//! and, where the message names them, its file, line and key; a panic in the crate
//! is caught and raised as one too. Long calls release the GIL, run on a pool of
//! `threads` threads (rayon's default: one per core), and stop between solver
//! iterations on Ctrl-C (`atiim::calibrate::interrupt`), raising `KeyboardInterrupt`.

use atiim::calibrate::fit::fit_experiment;
use atiim::calibrate::interrupt;
use atiim::calibrate::record::FitRecord;
use atiim::cli::CliError;
use atiim::io::compounds::{self, Compounds};
use atiim::io::tekscan::{self, FrameChoice};
use atiim::model::contact::PressureMap;
use atiim::model::friction::FilmSolver;
use atiim::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
use atiim::simulate::{ParamsFile, Request, SimulateError};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

create_exception!(
    _atiim,
    AtiimError,
    PyValueError,
    "An input the workbench refuses: the message is the command line's, and \
     `file`, `line` and `key` name where it is (None where the message names none)."
);

/// The error as the CLI prints it (without `atiim: error:`), with its place.
struct Failure {
    message: String,
    /// The file and line the typed error names (a missing file too, which the
    /// message alone cannot tell from text); None: read from the message
    place: Option<(String, Option<usize>)>,
}

impl From<CliError> for Failure {
    fn from(e: CliError) -> Self {
        let place = match &e {
            CliError::Io(io) => Some((io.file().display().to_string(), io.line())),
            _ => None,
        };
        Failure {
            message: e.to_string(),
            place,
        }
    }
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure {
            message,
            place: None,
        }
    }
}

/// `path:line: …` or `path: …` at the start of a message: the file and line it names
/// (a path the message starts with, that exists on disk).
fn place(message: &str) -> (Option<String>, Option<usize>) {
    let head = message.split(": ").next().unwrap_or("");
    if let Some((file, line)) = head.rsplit_once(':') {
        if let Ok(n) = line.parse::<usize>() {
            if Path::new(file).exists() {
                return (Some(file.to_string()), Some(n));
            }
        }
    }
    if !head.is_empty() && head != message && Path::new(head).exists() {
        return (Some(head.to_string()), None);
    }
    (None, None)
}

/// The key a message names: "unknown field `k`", "key `k`", "`[table] k`".
fn key(message: &str) -> Option<String> {
    for lead in ["field `", "key `", "`["] {
        if let Some(i) = message.find(lead) {
            let rest = &message[i + lead.len()..];
            let end = rest.find('`')?;
            let k = &rest[..end];
            return Some(if lead == "`[" {
                k.rsplit(' ').next().unwrap_or(k).to_string()
            } else {
                k.to_string()
            });
        }
    }
    None
}

impl Failure {
    fn into_py(self, py: Python<'_>) -> PyErr {
        let (file, line) = match self.place.clone() {
            Some((f, l)) => (Some(f), l),
            None => place(&self.message),
        };
        let err = AtiimError::new_err(self.message.clone());
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail.
        let _ = v.setattr("message", &self.message);
        let _ = v.setattr("file", file);
        let _ = v.setattr("line", line);
        let _ = v.setattr("key", key(&self.message));
        err
    }
}

fn fail(py: Python<'_>, e: impl Into<Failure>) -> PyErr {
    e.into().into_py(py)
}

/// Runs `work` off the GIL on `threads` threads (rayon's pool of that size; the
/// global pool when None), checking for Ctrl-C every 50 ms: on one the calibration
/// is asked to stop between iterations, the call waits for it and raises
/// `KeyboardInterrupt`. A panic in the crate becomes an `AtiimError`.
fn run_interruptible<T, W>(py: Python<'_>, threads: Option<usize>, work: W) -> PyResult<T>
where
    T: Send,
    W: FnOnce() -> Result<T, Failure> + Send,
{
    let pool = match threads {
        None => None,
        Some(n) if atiim::cli::threads_refused("threads", n).is_some() => {
            let why = atiim::cli::threads_refused("threads", n).unwrap_or_default();
            return Err(fail(py, why.replace("leave it unset", "None")));
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| fail(py, format!("threads = {n}: {e}")))?,
        ),
    };
    let running = interrupt::begin();
    let outcome: Result<Result<T, Failure>, PyErr> = std::thread::scope(|s| {
        let (tx, rx) = std::sync::mpsc::channel();
        s.spawn(move || {
            let guarded = std::panic::AssertUnwindSafe(work);
            let run = move || std::panic::catch_unwind(guarded);
            let r = match &pool {
                Some(p) => p.install(run),
                None => run(),
            };
            let r = r.unwrap_or_else(|p| {
                let what = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "a panic".to_string());
                Err(Failure::from(format!(
                    "internal error in the atiim crate (please report it): {what}"
                )))
            });
            let _ = tx.send(r);
        });
        py.detach(move || loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                // Stopped by a Ctrl-C that reached another thread (a call outside
                // Python's main thread never sees the signal: the module's SIGINT
                // handler asked every calibration to stop): raised as one here too.
                Ok(Err(_)) if interrupt::requested() => {
                    return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                        "the calibration was interrupted (Ctrl-C)",
                    ))
                }
                Ok(r) => return Ok(r),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        interrupt::request();
                        let _ = rx.recv();
                        return Err(e);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Ok(Err(Failure::from(
                        "internal error: the worker thread ended without a result".to_string(),
                    )))
                }
            }
        })
    });
    drop(running);
    outcome?.map_err(|f| f.into_py(py))
}

/// Asks every running calibration of the process to stop after its current
/// iteration (the module's SIGINT handler calls it: Python runs signal handlers in
/// its main thread only, and fits in other threads would run on).
#[pyfunction]
fn _interrupt() {
    interrupt::request();
}

/// A file parsed once per content: parsed again when its bytes change (their
/// SHA-256, not the modification time: `cp -p`, `tar x`, `rsync -t` and coarse
/// clocks write new content under the old time).
struct Cached<T> {
    stamp: Option<String>,
    value: Arc<T>,
}

type Cache<T> = Mutex<HashMap<PathBuf, Cached<T>>>;

fn cached<T>(
    cache: &'static OnceLock<Cache<T>>,
    path: &Path,
    read: impl FnOnce(&Path) -> Result<T, atiim::io::IoError>,
) -> Result<Arc<T>, Failure> {
    let stamp = atiim::report::provenance::hash_file(path).ok();
    let map = cache.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = map.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(c) = map.get(path) {
        if c.stamp.is_some() && c.stamp == stamp {
            return Ok(c.value.clone());
        }
    }
    let value = Arc::new(read(path).map_err(|e| Failure::from(CliError::Io(e)))?);
    map.insert(
        path.to_path_buf(),
        Cached {
            stamp,
            value: value.clone(),
        },
    );
    Ok(value)
}

static COMPOUNDS: OnceLock<Cache<Compounds>> = OnceLock::new();
static PARAMS: OnceLock<Cache<ParamsFile>> = OnceLock::new();

/// read_map(path, frame=None, leading_edge="first_row")
/// --
///
/// The Tekscan export at `path` as a pressure grid: a dict with `pressure` (numpy
/// array, rows along rolling × columns across, Pa, 0 off the contact), `dx` (m,
/// along rolling), `dy` (m, across), `load_N` (Σ p·ΔA) and `warnings`. `frame`
/// picks the frame labelled `Frame K` (default: the mean of all frames);
/// `leading_edge="last_row"` flips a map recorded the other way round.
#[pyfunction]
#[pyo3(signature = (path, frame=None, leading_edge="first_row"))]
fn read_map<'py>(
    py: Python<'py>,
    path: PathBuf,
    frame: Option<i64>,
    leading_edge: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let flip = match leading_edge {
        "first_row" => false,
        "last_row" => true,
        other => {
            return Err(fail(
                py,
                format!("leading_edge = `{other}`: expected `first_row` or `last_row`"),
            ))
        }
    };
    let export = tekscan::read(&path).map_err(|e| fail(py, CliError::Io(e)))?;
    let choice = frame.map_or(FrameChoice::Mean, FrameChoice::Number);
    let mut map = export
        .pressure_map(choice, &path)
        .map_err(|e| fail(py, CliError::Io(e)))?;
    if flip {
        map = map.flipped_rows();
    }
    let d = PyDict::new(py);
    let load = map.load();
    let grid = numpy::ndarray::Array2::from_shape_vec((map.rows, map.cols), map.pressure)
        .map_err(|e| fail(py, format!("{}: {e}", path.display())))?;
    d.set_item("pressure", grid.into_pyarray(py))?;
    d.set_item("dx", map.dx)?;
    d.set_item("dy", map.dy)?;
    d.set_item("load_N", load)?;
    d.set_item("warnings", export.warnings.clone())?;
    Ok(d)
}

fn named<T: Copy>(
    py: Python<'_>,
    what: &str,
    value: &str,
    parse: impl Fn(&str) -> Option<T>,
    names: &[&str],
) -> PyResult<T> {
    parse(value).ok_or_else(|| {
        fail(
            py,
            format!("{what} = `{value}`: expected one of {}", names.join(", ")),
        )
    })
}

/// simulate(pressure, dx, dy, compounds, tire, speed, slip, ice_temp, ...)
/// --
///
/// The forward model on one pressure grid, as `atiim simulate` computes it; see
/// the package's `atiim.simulate` for the arguments. Returns `(record, fields)`:
/// the record of `atiim simulate --json` as a dict, and with `fields=True` a dict
/// of numpy arrays over the grid (NaN off the contact).
#[pyfunction]
#[pyo3(signature = (pressure, dx, dy, compounds, tire, speed, slip, ice_temp,
    tire_temp=None, threshold_kpa=0.0, params=None, f=None, d=None, gradz=None, l=None,
    mu_s=None, beta=None, k_t=None, f_rr=None, thermal="point-source",
    observation="direct", weighting="area", beta_effusivity=false, film="approx",
    fields=false))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    pressure: PyReadonlyArray2<'py, f64>,
    dx: f64,
    dy: f64,
    compounds: PathBuf,
    tire: &str,
    speed: f64,
    slip: f64,
    ice_temp: f64,
    tire_temp: Option<f64>,
    threshold_kpa: f64,
    params: Option<PathBuf>,
    f: Option<f64>,
    d: Option<f64>,
    gradz: Option<f64>,
    l: Option<f64>,
    mu_s: Option<f64>,
    beta: Option<f64>,
    k_t: Option<f64>,
    f_rr: Option<f64>,
    thermal: &str,
    observation: &str,
    weighting: &str,
    beta_effusivity: bool,
    film: &str,
    fields: bool,
) -> PyResult<(Bound<'py, PyAny>, Option<Bound<'py, PyDict>>)> {
    let variant = Variant {
        thermal: named(
            py,
            "thermal",
            thermal,
            ThermalReading::parse,
            &ThermalReading::NAMES,
        )?,
        observation: named(
            py,
            "observation",
            observation,
            Observation::parse,
            &Observation::NAMES,
        )?,
        beta: if beta_effusivity {
            HeatPartition::Effusivity
        } else {
            HeatPartition::Number
        },
        weighting: named(
            py,
            "weighting",
            weighting,
            Weighting::parse,
            &Weighting::NAMES,
        )?,
    };
    if beta_effusivity && beta.is_some() {
        return Err(fail(
            py,
            "beta and beta_effusivity=True: give one of them".to_string(),
        ));
    }
    let film = named(py, "film", film, FilmSolver::parse, &FilmSolver::NAMES)?;
    let shape = pressure.shape();
    let (rows, cols) = (shape[0], shape[1]);
    // the grids the CLI reads (a Tekscan header's ROWS × COLS), no larger
    if rows.saturating_mul(cols) > atiim::io::tekscan::MAX_SENSELS {
        return Err(fail(
            py,
            format!(
                "pressure is {rows} × {cols} cells: at most {} (the largest map the command line reads)",
                atiim::io::tekscan::MAX_SENSELS
            ),
        ));
    }
    let map = PressureMap {
        rows,
        cols,
        dx,
        dy,
        pressure: pressure.as_array().iter().copied().collect(),
    };
    if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
        return Err(fail(
            py,
            format!("dx = {dx}, dy = {dy}: the cell spacing must be finite and > 0 (m)"),
        ));
    }
    if let Some(bad) = map.pressure.iter().find(|p| !p.is_finite() || **p < 0.0) {
        return Err(fail(
            py,
            format!("pressure holds {bad}: every cell must be finite and ≥ 0 (Pa)"),
        ));
    }
    let table = cached(&COMPOUNDS, &compounds, compounds::read).map_err(|e| e.into_py(py))?;
    let tc = table
        .tire(tire, &compounds)
        .map_err(|e| fail(py, CliError::Io(e)))?;
    let from_params = match &params {
        None => None,
        Some(p) => Some(cached(&PARAMS, p, ParamsFile::read).map_err(|e| e.into_py(py))?),
    };
    let given = atiim::simulate::given([f, d, gradz, l, mu_s, beta, k_t, f_rr]);
    let req = Request {
        tire,
        speed_mps: speed,
        slip,
        ice_temp_c: ice_temp,
        tire_temp_c: tire_temp,
        threshold_pa: atiim::units::from_kpa(threshold_kpa),
        given,
        params: match &from_params {
            Some(pf) => Some(pf.tire(tire).map_err(|e| fail(py, CliError::Io(e)))?),
            None => None,
        },
        variant,
        film,
        fields,
        context: "simulate (a pressure grid from Python)".to_string(),
    };
    // Inputs from a fit that does not describe its data carry its verdict.
    let warnings = from_params
        .as_ref()
        .map_or_else(Vec::new, |pf| pf.warnings.clone());
    let sim = py
        .detach(|| atiim::simulate::run(&map, tc, &req, warnings))
        .map_err(|e| {
            fail(
                py,
                match e {
                    SimulateError::Model { context, source } => CliError::Model { context, source },
                    other => CliError::Input(other.to_string()),
                },
            )
        })?;
    let record = pythonize::pythonize(py, &sim.record)
        .map_err(|e| fail(py, format!("the simulate record: {e}")))?;
    let out = match &sim.fields {
        None => None,
        Some(cf) => Some(fields_dict(py, cf)?),
    };
    Ok((record, out))
}

/// The cell fields as (rows, cols) numpy arrays: NaN (False, 0) off the contact.
fn fields_dict<'py>(
    py: Python<'py>,
    cf: &atiim::model::pipeline::CellFields,
) -> PyResult<Bound<'py, PyDict>> {
    let (r, c) = (cf.rows, cf.cols);
    let d = PyDict::new(py);
    let grid = |v: &[Option<f64>]| {
        numpy::ndarray::Array2::from_shape_fn((r, c), |(i, j)| v[i * c + j].unwrap_or(f64::NAN))
    };
    d.set_item("pressure", grid(&cf.pressure).into_pyarray(py))?;
    d.set_item("dT", grid(&cf.dt).into_pyarray(py))?;
    d.set_item("film_height", grid(&cf.film_height).into_pyarray(py))?;
    d.set_item("mu_visc", grid(&cf.mu_visc).into_pyarray(py))?;
    let contact =
        numpy::ndarray::Array2::from_shape_fn((r, c), |(i, j)| cf.pressure[i * c + j].is_some());
    d.set_item("contact", contact.into_pyarray(py))?;
    let wet =
        numpy::ndarray::Array2::from_shape_fn((r, c), |(i, j)| cf.wet[i * c + j].unwrap_or(false));
    d.set_item("wet", wet.into_pyarray(py))?;
    let regime = numpy::ndarray::Array2::from_shape_fn((r, c), |(i, j)| {
        cf.regime[i * c + j].map_or(0_i8, |g| g as i8)
    });
    d.set_item("regime", regime.into_pyarray(py))?;
    Ok(d)
}

/// A table of the crate (the one it writes as CSV and Parquet) as a dict of
/// columns: numbers as float64 numpy arrays (null as NaN), everything else as lists
/// of strings.
fn columns<'py>(py: Python<'py>, df: &polars::prelude::DataFrame) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for c in df.columns() {
        let s = c.as_materialized_series();
        let name = s.name().as_str();
        if s.dtype().is_primitive_numeric() {
            let v: Vec<f64> = s
                .cast(&polars::prelude::DataType::Float64)
                .and_then(|f| {
                    f.f64()
                        .map(|a| a.iter().map(|x| x.unwrap_or(f64::NAN)).collect())
                })
                .map_err(|e| fail(py, format!("column {name}: {e}")))?;
            d.set_item(name, v.into_pyarray(py))?;
        } else {
            let v: Vec<String> = s
                .cast(&polars::prelude::DataType::String)
                .and_then(|t| {
                    t.str()
                        .map(|a| a.iter().map(|x| x.unwrap_or("").to_string()).collect())
                })
                .map_err(|e| fail(py, format!("column {name}: {e}")))?;
            d.set_item(name, v)?;
        }
    }
    Ok(d)
}

/// fit(experiment, out=None, threads=None)
/// --
///
/// Calibrates the experiment as `atiim fit` does. Returns a dict: `record` (fit.json
/// as a dict), `residuals` (the columns of residuals.csv), `covariance` (per tire: the names
/// and the matrix of the free inputs in SI, first order in log-space inputs). With
/// `out`, the report folder is written as `atiim fit --out` writes it.
#[pyfunction]
#[pyo3(signature = (experiment, out=None, threads=None))]
fn fit<'py>(
    py: Python<'py>,
    experiment: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let fit = run_interruptible(py, threads, move || {
        let exp = atiim::cli::read_experiment(&experiment).map_err(CliError::Io)?;
        // the folder's lock and the CLI's checks (its inputs, another report's folder),
        // held until the report is written
        let _lock = match &out {
            Some(out) => Some(atiim::cli::fit::claim_fit_out(&exp, out)?),
            None => None,
        };
        let fit = fit_experiment(&exp, &|_, _| {}).map_err(CliError::from)?;
        if let Some(out) = &out {
            atiim::report::fit::write_fit_report_of(&exp, &fit, out).map_err(CliError::Io)?;
        }
        Ok(fit)
    })?;
    let record = FitRecord::new(&fit);
    let d = PyDict::new(py);
    d.set_item(
        "record",
        pythonize::pythonize(py, &record).map_err(|e| fail(py, format!("fit.json: {e}")))?,
    )?;
    let covariance = PyDict::new(py);
    for t in &fit.tires {
        let tr = &record.tires[&t.tire];
        let names: Vec<String> = tr
            .params
            .iter()
            .filter(|(_, p)| p.vary && p.stderr.is_some())
            .map(|(n, _)| n.clone())
            .collect();
        let n = names.len();
        let m = PyArray2::<f64>::zeros(py, [n, n], false);
        {
            let mut view = m.readwrite();
            let mut a = view.as_array_mut();
            for (i, ni) in names.iter().enumerate() {
                for (j, nj) in names.iter().enumerate() {
                    a[[i, j]] = tr
                        .covariance
                        .get(ni)
                        .and_then(|row| row.get(nj))
                        .copied()
                        .unwrap_or(f64::NAN);
                }
            }
        }
        covariance.set_item(&t.tire, (names, m))?;
    }
    let table = atiim::report::fit::residual_table(&fit)
        .map_err(|e| fail(py, format!("residuals: {e}")))?;
    d.set_item("residuals", columns(py, &table)?)?;
    d.set_item("covariance", covariance)?;
    Ok(d)
}

/// read_campaign(path)
/// --
///
/// A campaign folder as a fit reads it (its problems an `AtiimError`, as `atiim
/// validate` words them): a dict with `name`, `synthetic`, `leading_edge`,
/// `compounds` (the resolved path), `truth` (per tire, SI) and `tests` (columns
/// of tests.csv with SI values, σ filled in where the file leaves it blank, the
/// slip in Eq. 30's sign, `map` resolved against the folder, `line` in tests.csv).
#[pyfunction]
fn read_campaign<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let (camp, problems) = atiim::io::campaign::load_for(&path, atiim::io::campaign::Purpose::Fit);
    let camp = camp.ok_or_else(|| {
        fail(
            py,
            CliError::from(atiim::calibrate::CalibrationError::Campaign {
                file: path.display().to_string(),
                problems: problems.errors().map(ToString::to_string).collect(),
            }),
        )
    })?;
    let d = PyDict::new(py);
    d.set_item("name", &camp.meta.name)?;
    d.set_item("synthetic", camp.meta.synthetic)?;
    d.set_item("leading_edge", camp.meta.leading_edge.name())?;
    d.set_item("compounds", camp.meta.compounds.display().to_string())?;
    let truth = PyDict::new(py);
    for (tire, set) in &camp.meta.truth {
        let t = PyDict::new(py);
        for (p, v) in set {
            t.set_item(p.name(), v)?;
        }
        truth.set_item(tire, t)?;
    }
    d.set_item("truth", truth)?;
    let ts = &camp.tests;
    let tests = PyDict::new(py);
    let strings = |f: &dyn Fn(&atiim::io::campaign::TestPoint) -> String| -> Vec<String> {
        ts.iter().map(f).collect()
    };
    let numbers = |f: &dyn Fn(&atiim::io::campaign::TestPoint) -> f64| -> Vec<f64> {
        ts.iter().map(f).collect()
    };
    tests.set_item("test_id", strings(&|t| t.id.clone()))?;
    tests.set_item("tire", strings(&|t| t.tire.clone()))?;
    tests.set_item("mode", strings(&|t| t.mode.name().to_string()))?;
    for (name, v) in [
        ("load_N", numbers(&|t| t.load)),
        ("inflation_Pa", numbers(&|t| t.inflation)),
        ("tire_temp_C", numbers(&|t| t.tire_temp_c)),
        ("ice_temp_C", numbers(&|t| t.ice_temp_c)),
        ("speed_mps", numbers(&|t| t.speed)),
        ("slip", numbers(&|t| t.slip)),
        ("fx_N", numbers(&|t| t.fx)),
        ("fx_sigma_N", numbers(&|t| t.fx_sigma)),
        (
            "dT_meas_C",
            numbers(&|t| t.dt_meas.map_or(f64::NAN, |m| m.0)),
        ),
        (
            "dT_sigma_C",
            numbers(&|t| t.dt_meas.map_or(f64::NAN, |m| m.1)),
        ),
    ] {
        tests.set_item(name, v.into_pyarray(py))?;
    }
    tests.set_item("map", strings(&|t| t.map.display().to_string()))?;
    tests.set_item("line", ts.iter().map(|t| t.line).collect::<Vec<_>>())?;
    d.set_item("tests", tests)?;
    Ok(d)
}

/// run(args, threads=None)
/// --
///
/// One `atiim` command line (without the program's name), run in-process: True
/// where it exits 0, False where it exits 1 with its report written; an error
/// raises `AtiimError` with the message the command prints.
#[pyfunction]
#[pyo3(signature = (args, threads=None))]
fn run(py: Python<'_>, args: Vec<String>, threads: Option<usize>) -> PyResult<bool> {
    run_interruptible(py, threads, move || {
        atiim::cli::run_args(args).map_err(Failure::from)
    })
}

#[pymodule]
fn _atiim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("AtiimError", m.py().get_type::<AtiimError>())?;
    m.add_function(wrap_pyfunction!(_interrupt, m)?)?;
    m.add_function(wrap_pyfunction!(read_map, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_campaign, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
