//! `tdectl._native`: the Python bindings of tdectl (the package `tdectl` in `python/tdectl/`
//! wraps them; docs/python.md). Every function checks its inputs and raises `ValueError` naming
//! the field and the value; nothing panics across the boundary. A controller step copies the
//! caller's arrays into buffers allocated when the controller was built.

use nalgebra::DVector;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods, ToPyArray};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::path::{Path, PathBuf};
use tdectl_control::{Measurement, ReferenceSample};
use tdectl_experiments::{embed, load_scenario, parse_scenario, Embedded, LoadedScenario};
use tdectl_model::{robots, Data, Model as RsModel};
use tdectl_sim::{Differentiation, SensorSettings, Sensors as RsSensors, TorqueSource};

/// A vector and a matrix, as returned to Python.
type VecMat<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);
/// Three vectors (q, v, a).
type Vec3<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A vector argument of length `n`, named `field` in the error.
fn vector(field: &str, a: &PyReadonlyArray1<'_, f64>, n: usize) -> PyResult<()> {
    let len = a.len();
    if len != n {
        return Err(PyValueError::new_err(format!("{field}: length {len}, expected {n}")));
    }
    Ok(())
}

fn copy_into(field: &str, dst: &mut DVector<f64>, a: &PyReadonlyArray1<'_, f64>) -> PyResult<()> {
    vector(field, a, dst.len())?;
    match a.as_slice() {
        Ok(s) => dst.as_mut_slice().copy_from_slice(s),
        Err(_) => {
            for (d, s) in dst.iter_mut().zip(a.as_array().iter()) {
                *d = *s;
            }
        }
    }
    Ok(())
}

/// A rows × cols numpy array of `at(i, j)`.
fn matrix<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    at: impl Fn(usize, usize) -> f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let r: Vec<Vec<f64>> = (0..rows).map(|i| (0..cols).map(|j| at(i, j)).collect()).collect();
    PyArray2::from_vec2(py, &r).map_err(value_error)
}

fn to_vec(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// A robot model: a built-in robot or a URDF file, with joints locked.
#[pyclass(module = "tdectl._native")]
struct Model {
    model: RsModel,
    data: Data,
}

impl Model {
    fn frame(&self, name: &str) -> PyResult<tdectl_model::FrameId> {
        self.model.frame_id(name).map_err(value_error)
    }

    fn check(&self, field: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
        vector(field, a, self.model.nv())?;
        Ok(to_vec(a))
    }
}

#[pymethods]
impl Model {
    /// `robot`: a built-in name (planar3, planar3_vertical, iiwa14) or a URDF path; `lock`:
    /// {joint: position} fixed before anything else (mimic followers of a locked leader move
    /// with it).
    #[new]
    #[pyo3(signature = (robot, lock=None))]
    fn new(robot: &str, lock: Option<std::collections::BTreeMap<String, f64>>) -> PyResult<Self> {
        let locks: Vec<(String, f64)> = lock.unwrap_or_default().into_iter().collect();
        let l: Vec<(&str, f64)> = locks.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        let model = robots::load_robot_locked(robot, &l).map_err(value_error)?;
        let data = Data::new(&model);
        Ok(Self { model, data })
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Degrees of freedom.
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Movable joints' names, in q order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// Frame (link) names.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Joint limits: a dict of arrays `lower`, `upper` (rad or m), `velocity`, `effort`.
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let j = self.model.joints();
        let col = |f: &dyn Fn(&tdectl_model::Joint) -> f64| j.iter().map(f).collect::<Vec<f64>>();
        d.set_item("lower", col(&|j| j.limits.lower).to_pyarray(py))?;
        d.set_item("upper", col(&|j| j.limits.upper).to_pyarray(py))?;
        d.set_item("velocity", col(&|j| j.limits.velocity).to_pyarray(py))?;
        d.set_item("effort", col(&|j| j.limits.effort).to_pyarray(py))?;
        Ok(d)
    }

    /// Warnings the URDF was accepted with.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.model.warnings().iter().map(|w| w.to_string()).collect()
    }

    /// Inverse dynamics τ = M(q)q̈ + C(q, q̇)q̇ + g(q) (RNEA).
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
        a: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v, a) = (self.check("q", &q)?, self.check("v", &v)?, self.check("a", &a)?);
        let t = tdectl_model::rnea(&self.model, &mut self.data, &q, &v, &a).map_err(value_error)?;
        Ok(t.as_slice().to_pyarray(py))
    }

    /// The joint-space inertia matrix M(q) (CRBA), with rotor inertia on its diagonal.
    fn crba<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.check("q", &q)?;
        let m = tdectl_model::crba(&self.model, &mut self.data, &q).map_err(value_error)?;
        matrix(py, m.nrows(), m.ncols(), |i, j| m[(i, j)])
    }

    /// h(q, q̇) = C(q, q̇)q̇ + g(q).
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.check("q", &q)?, self.check("v", &v)?);
        let h = tdectl_model::nonlinear_effects(&self.model, &mut self.data, &q, &v).map_err(value_error)?;
        Ok(h.as_slice().to_pyarray(py))
    }

    /// g(q).
    fn gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.check("q", &q)?;
        let g = tdectl_model::gravity_torque(&self.model, &mut self.data, &q).map_err(value_error)?;
        Ok(g.as_slice().to_pyarray(py))
    }

    /// Forward dynamics q̈ = M⁻¹(τ − h) (ABA).
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
        tau: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v, t) = (self.check("q", &q)?, self.check("v", &v)?, self.check("tau", &tau)?);
        let a = tdectl_model::aba(&self.model, &mut self.data, &q, &v, &t).map_err(value_error)?;
        Ok(a.as_slice().to_pyarray(py))
    }

    /// A frame's world pose at q: (translation (3,), rotation (3, 3)).
    fn frame_pose<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        frame: &str,
    ) -> PyResult<VecMat<'py>> {
        let q = self.check("q", &q)?;
        let id = self.frame(frame)?;
        tdectl_model::forward_kinematics(&self.model, &mut self.data, &q).map_err(value_error)?;
        let p = tdectl_model::frame_placement(&self.model, &self.data, id).map_err(value_error)?;
        Ok((p.translation.as_slice().to_pyarray(py), matrix(py, 3, 3, |i, j| p.rotation[(i, j)])?))
    }

    /// The frame Jacobian at q (6 × n: linear velocity of the origin, then angular velocity, both
    /// in world axes).
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.check("q", &q)?;
        let id = self.frame(frame)?;
        let j = tdectl_model::frame_jacobian(&self.model, &mut self.data, &q, id).map_err(value_error)?;
        matrix(py, 6, j.ncols(), |r, c| j[(r, c)])
    }

    /// J̇(q, q̇)q̇ of a frame (6: linear, then angular; world axes).
    fn frame_jdot_qdot<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (self.check("q", &q)?, self.check("v", &v)?);
        let id = self.frame(frame)?;
        let a =
            tdectl_model::frame_jdot_qdot(&self.model, &mut self.data, &q, &v, id).map_err(value_error)?;
        Ok(a.as_slice().to_pyarray(py))
    }
}

/// A scenario from a file (with `key=value` overrides) or from a JSON document shaped like one.
fn loaded(
    path: Option<&str>,
    json: Option<&str>,
    base: Option<&str>,
    overrides: Vec<String>,
) -> PyResult<LoadedScenario> {
    match (path, json) {
        (Some(p), None) => load_scenario(Path::new(p), &overrides).map_err(value_error),
        (None, Some(text)) => {
            let mut doc: serde_json::Value = serde_json::from_str(text).map_err(value_error)?;
            let obj = doc.as_object_mut().ok_or_else(|| PyValueError::new_err("config: expected a dict"))?;
            // A controller outside a run: a nominal duration, and a reference only to give its shape.
            obj.entry("duration").or_insert(serde_json::json!(1.0));
            let no_tasks = obj.get("tasks").is_none_or(|t| t.as_array().is_none_or(|a| a.is_empty()));
            if no_tasks && !obj.contains_key("reference") {
                let q = match obj.get("initial_q").cloned() {
                    Some(q) => q,
                    None => serde_json::json!(mid_range(obj, base)?),
                };
                obj.insert("reference".into(), serde_json::json!({"kind": "set_point", "q": q}));
            }
            let value =
                toml::Value::try_from(&doc).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
            let text = toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
            let scenario = parse_scenario(&text, &overrides, "config").map_err(value_error)?;
            let base = PathBuf::from(base.unwrap_or("."));
            Ok(LoadedScenario { scenario, name: "python".into(), base_dir: base })
        }
        _ => Err(PyValueError::new_err("give a scenario path or a config, not both")),
    }
}

/// For a joint controller's config with neither a reference nor `initial_q`: the middle of each
/// joint's range (0 where a side is unbounded), a set-point only to give the reference its shape.
fn mid_range(obj: &serde_json::Map<String, serde_json::Value>, base: Option<&str>) -> PyResult<Vec<f64>> {
    let robot = obj.get("robot").and_then(|r| r.as_str()).ok_or_else(|| {
        PyValueError::new_err("config: `robot` (a built-in name or a URDF path) is required")
    })?;
    let locks: Vec<(String, f64)> = obj
        .get("lock")
        .and_then(|l| l.as_object())
        .map(|l| l.iter().filter_map(|(k, v)| v.as_f64().map(|v| (k.clone(), v))).collect())
        .unwrap_or_default();
    let l: Vec<(&str, f64)> = locks.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    let path = match (robots::urdf(robot), base) {
        (None, Some(b)) if !Path::new(robot).is_absolute() => {
            Path::new(b).join(robot).to_string_lossy().into_owned()
        }
        _ => robot.to_string(),
    };
    let model = robots::load_robot_locked(&path, &l).map_err(value_error)?;
    Ok(model
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                0.0
            }
        })
        .collect())
}

/// `set` as `key=value` overrides, each value written as TOML: a Python string as a string, a
/// bool, an int or float (numpy scalars too), and lists, tuples or 1-D arrays of them.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    if let Some(d) = set {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            out.push(format!("{key}={}", toml_value(&key, &v)?));
        }
    }
    Ok(out)
}

fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = v.downcast::<pyo3::types::PyString>() {
        return Ok(toml::Value::String(s.to_string()).to_string());
    }
    if let Ok(b) = v.downcast::<pyo3::types::PyBool>() {
        return Ok(b.is_true().to_string());
    }
    if v.is_instance_of::<pyo3::types::PyInt>() {
        return Ok(v.extract::<i64>()?.to_string());
    }
    if let Ok(x) = v.extract::<f64>() {
        if !x.is_finite() {
            return Err(PyValueError::new_err(format!("set[{key}] = {x}: not a finite number")));
        }
        return Ok(format!("{x:?}"));
    }
    if let Ok(items) = v.try_iter() {
        let parts = items.map(|item| toml_value(key, &item?)).collect::<PyResult<Vec<_>>>()?;
        return Ok(format!("[{}]", parts.join(", ")));
    }
    Err(PyValueError::new_err(format!(
        "set[{key}]: {} is not a TOML value (str, bool, number or a list of them)",
        v.repr()?
    )))
}

/// A controller as a scenario describes it, for a loop of the caller's own.
#[pyclass(module = "tdectl._native", unsendable)]
struct Controller {
    e: Embedded,
    meas: Measurement,
    reference: ReferenceSample,
    /// Preview samples set aside while a step uses fewer than the controller reads.
    spare: Vec<ReferenceSample>,
    diag: Vec<f64>,
    tau: Vec<f64>,
}

impl Controller {
    fn from_embedded(e: Embedded) -> Self {
        let n = e.model.nv();
        let mut reference = e.template.clone();
        let k = e.controller.preview();
        reference.preview = vec![e.template.clone(); k];
        let diag = vec![0.0; e.diag_names.len()];
        Self {
            e,
            meas: Measurement::zeros(n),
            reference,
            spare: Vec::with_capacity(k),
            diag,
            tau: vec![0.0; n],
        }
    }

    fn measurement(
        &mut self,
        time: f64,
        q: &PyReadonlyArray1<'_, f64>,
        v: &PyReadonlyArray1<'_, f64>,
        a: &PyReadonlyArray1<'_, f64>,
        tau_prev: &PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        self.meas.time = time;
        copy_into("q", &mut self.meas.q, q)?;
        copy_into("v", &mut self.meas.v, v)?;
        copy_into("a", &mut self.meas.a, a)?;
        copy_into("tau_prev", &mut self.meas.tau_prev, tau_prev)
    }

    /// The scenario's own reference at `time`, with the preview the controller asks for.
    fn sample_reference(&mut self, time: f64) {
        let dt = self.e.sample_time;
        let mut preview = std::mem::take(&mut self.reference.preview);
        self.e.reference.sample(time, &mut self.reference);
        for (i, p) in preview.iter_mut().enumerate() {
            self.e.reference.sample(time + (i + 1) as f64 * dt, p);
        }
        self.reference.preview = preview;
    }

    /// One reference sample from arrays: a joint target, or task targets in template order.
    fn fill(
        target: &mut ReferenceSample,
        joint: Option<&Bound<'_, PyAny>>,
        tasks: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        if let Some(j) = target.joint.as_mut() {
            let Some(arg) = joint else {
                return Err(PyValueError::new_err(
                    "reference: this controller tracks a joint target: give q_ref (and v_ref, a_ref)",
                ));
            };
            let t = arg
                .downcast::<PyTuple>()
                .map_err(|_| PyValueError::new_err("joint reference: a tuple (q_ref, v_ref, a_ref)"))?;
            for (k, (name, dst)) in
                [("q_ref", &mut j.q), ("v_ref", &mut j.v), ("a_ref", &mut j.a)].into_iter().enumerate()
            {
                let item = t.get_item(k)?;
                if item.is_none() {
                    dst.fill(0.0);
                    continue;
                }
                let arr: PyReadonlyArray1<'_, f64> =
                    item.extract().map_err(|_| PyValueError::new_err(format!("{name}: a float array")))?;
                copy_into(name, dst, &arr)?;
            }
            return Ok(());
        }
        let Some(arg) = tasks else {
            return Err(PyValueError::new_err(format!(
                "reference: this controller tracks tasks {:?}: give tasks=[(x, v, a), ...] in that order",
                target.tasks.iter().map(|t| t.name.as_str()).collect::<Vec<_>>()
            )));
        };
        let list = arg
            .downcast::<PyList>()
            .map_err(|_| PyValueError::new_err("tasks: a list of (x, v, a) tuples"))?;
        if list.len() != target.tasks.len() {
            return Err(PyValueError::new_err(format!(
                "tasks: {} given, the controller has {}",
                list.len(),
                target.tasks.len()
            )));
        }
        for (t, item) in target.tasks.iter_mut().zip(list.iter()) {
            let tup = item
                .downcast::<PyTuple>()
                .map_err(|_| PyValueError::new_err(format!("tasks[{}]: a tuple (x, v, a)", t.name)))?;
            for (k, (name, dst)) in
                [("x", &mut t.x), ("v", &mut t.v), ("a", &mut t.a)].into_iter().enumerate()
            {
                let arr: PyReadonlyArray1<'_, f64> = tup
                    .get_item(k)?
                    .extract()
                    .map_err(|_| PyValueError::new_err(format!("task {}: {name}: a float array", t.name)))?;
                copy_into(&format!("task {}: {name}", t.name), dst, &arr)?;
            }
        }
        Ok(())
    }

    fn run_step<'py>(
        &mut self,
        py: Python<'py>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let tau = self.e.controller.step(&self.meas, &self.reference).map_err(value_error)?;
        self.tau.copy_from_slice(tau.as_slice());
        match out {
            Some(o) => {
                if o.len() != self.tau.len() {
                    return Err(PyValueError::new_err(format!(
                        "out: length {}, expected {}",
                        o.len(),
                        self.tau.len()
                    )));
                }
                {
                    let mut w = o.try_readwrite().map_err(value_error)?;
                    let s = w.as_slice_mut().map_err(value_error)?;
                    s.copy_from_slice(&self.tau);
                }
                Ok(o)
            }
            None => Ok(self.tau.as_slice().to_pyarray(py)),
        }
    }
}

#[pymethods]
impl Controller {
    /// The controller of a scenario file (`set`: {key: value} overrides, as `--set`).
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn from_scenario(path: &str, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let l = loaded(Some(path), None, None, overrides(set)?)?;
        Ok(Self::from_embedded(embed(&l).map_err(value_error)?))
    }

    /// The controller of a scenario-shaped config, as JSON text (`tdectl.Controller` builds it
    /// from a dict); `base`: the folder relative paths are read from.
    #[staticmethod]
    #[pyo3(signature = (json, base=None))]
    fn from_json(json: &str, base: Option<&str>) -> PyResult<Self> {
        let l = loaded(None, Some(json), base, Vec::new())?;
        Ok(Self::from_embedded(embed(&l).map_err(value_error)?))
    }

    /// The controller's name (`aismc`, `himpc`, `ibs+mhat_nominal`, …).
    #[getter]
    fn name(&self) -> String {
        self.e.controller_name.clone()
    }

    /// Degrees of freedom.
    #[getter]
    fn nv(&self) -> usize {
        self.e.model.nv()
    }

    /// T_s, s.
    #[getter]
    fn sample_time(&self) -> f64 {
        self.e.sample_time
    }

    /// Future reference samples a step reads (0 for all but the MPCs).
    #[getter]
    fn preview(&self) -> usize {
        self.e.controller.preview()
    }

    /// The start configuration of its scenario.
    #[getter]
    fn initial_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.e.initial_q.to_pyarray(py)
    }

    /// Task names in the order `step` takes their targets (empty for a joint controller).
    #[getter]
    fn task_names(&self) -> Vec<String> {
        self.e.template.tasks.iter().map(|t| t.name.clone()).collect()
    }

    /// Task coordinate counts, in the same order.
    #[getter]
    fn task_dims(&self) -> Vec<usize> {
        self.e.template.tasks.iter().map(|t| t.x.len()).collect()
    }

    /// The M̄ it took from `tdectl tde`'s suggestion, if it did (JSON).
    #[getter]
    fn m_bar_suggested(&self) -> Option<String> {
        self.e.m_bar_suggested.as_ref().and_then(|m| serde_json::to_string(m).ok())
    }

    /// One control step: the torque (N·m) for the measurement (time, q, v, a, tau_prev = the
    /// torque applied in the last period) and a reference given as arrays: `joint = (q_ref,
    /// v_ref, a_ref)` for a joint controller, `tasks = [(x, v, a), …]` for a task-space one, and
    /// for the MPCs `preview`, a list of the next samples in the same form (missing ones are
    /// extrapolated). `out`: an array to write the torque into.
    #[pyo3(signature = (time, q, v, a, tau_prev, joint=None, tasks=None, preview=None, out=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        time: f64,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
        a: PyReadonlyArray1<'_, f64>,
        tau_prev: PyReadonlyArray1<'_, f64>,
        joint: Option<Bound<'_, PyAny>>,
        tasks: Option<Bound<'_, PyAny>>,
        preview: Option<Bound<'_, PyList>>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.measurement(time, &q, &v, &a, &tau_prev)?;
        // Release the inputs' borrows: `out` may be one of them (the torque fed back).
        drop((q, v, a, tau_prev));
        self.reference.time = time;
        Self::fill(&mut self.reference, joint.as_ref(), tasks.as_ref())?;
        let dt = self.e.sample_time;
        let mut filled = Ok(());
        if let Some(p) = &preview {
            for (i, (item, s)) in p.iter().zip(self.reference.preview.iter_mut()).enumerate() {
                s.time = time + (i + 1) as f64 * dt;
                let (j, t) = if s.joint.is_some() { (Some(&item), None) } else { (None, Some(&item)) };
                filled = Self::fill(s, j, t);
                if filled.is_err() {
                    break;
                }
            }
        }
        filled?;
        // A preview shorter than the controller's: only the given samples (the controller
        // extrapolates past their end); the rest set aside without allocating.
        let given = preview.as_ref().map_or(0, |p| p.len());
        while self.reference.preview.len() > given {
            if let Some(s) = self.reference.preview.pop() {
                self.spare.push(s);
            }
        }
        let tau = self.run_step(py, out);
        while let Some(s) = self.spare.pop() {
            self.reference.preview.push(s);
        }
        tau
    }

    /// One control step against the scenario's own reference (sampled at `time`, with its
    /// preview), for a loop driven by the scenario file.
    #[pyo3(signature = (time, q, v, a, tau_prev, out=None))]
    #[allow(clippy::too_many_arguments)]
    fn step_scenario<'py>(
        &mut self,
        py: Python<'py>,
        time: f64,
        q: PyReadonlyArray1<'_, f64>,
        v: PyReadonlyArray1<'_, f64>,
        a: PyReadonlyArray1<'_, f64>,
        tau_prev: PyReadonlyArray1<'_, f64>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.measurement(time, &q, &v, &a, &tau_prev)?;
        drop((q, v, a, tau_prev));
        self.sample_reference(time);
        self.run_step(py, out)
    }

    /// The scenario's reference at `time`: {"q", "v", "a"} arrays, or {"tasks": {name: (x, v, a)}}.
    fn reference<'py>(&mut self, py: Python<'py>, time: f64) -> PyResult<Bound<'py, PyDict>> {
        self.sample_reference(time);
        let d = PyDict::new(py);
        if let Some(j) = &self.reference.joint {
            d.set_item("q", j.q.as_slice().to_pyarray(py))?;
            d.set_item("v", j.v.as_slice().to_pyarray(py))?;
            d.set_item("a", j.a.as_slice().to_pyarray(py))?;
        } else {
            let t = PyDict::new(py);
            for task in &self.reference.tasks {
                let x = (
                    task.x.as_slice().to_pyarray(py),
                    task.v.as_slice().to_pyarray(py),
                    task.a.as_slice().to_pyarray(py),
                );
                t.set_item(&task.name, x)?;
            }
            d.set_item("tasks", t)?;
        }
        Ok(d)
    }

    /// Back to the state it was built in (plans, integrators, adaptive gains, warm starts).
    fn reset(&mut self) {
        self.e.controller.reset();
    }

    /// The diagnostics of the last step, {name: value}.
    fn diagnostics<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.e.controller.diagnostics(&mut self.diag);
        let d = PyDict::new(py);
        for (k, v) in self.e.diag_names.iter().zip(&self.diag) {
            d.set_item(k, *v)?;
        }
        Ok(d)
    }

    /// The QPs of the last step: a list of {"name", "status", "iterations"} (empty for a
    /// controller without QPs).
    fn qp_stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let out = PyList::empty(py);
        let mut err = None;
        self.e.controller.visit_qps(&mut |qp| {
            let d = PyDict::new(py);
            let r = d
                .set_item("name", qp.name)
                .and_then(|_| d.set_item("status", format!("{:?}", qp.status)))
                .and_then(|_| d.set_item("iterations", qp.iterations))
                .and_then(|_| out.append(d));
            if let Err(e) = r {
                err = Some(e);
            }
        });
        match err {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }
}

/// The sensor model of a scenario or of given settings: quantized encoders and the backward
/// differences of Sec. 2.4.1 (or their low-passed form), as `tdectl run` measures.
#[pyclass(module = "tdectl._native")]
struct Sensors {
    sensors: RsSensors,
    dt: f64,
}

#[pymethods]
impl Sensors {
    /// `n` joints; `quantization` rad per count (one value or one per joint; 0 = ideal);
    /// `differentiation` "backward_difference" or "low_pass:<Hz>"; `noise_std` rad; `seed`.
    #[new]
    #[pyo3(signature = (n, sample_time, quantization=0.0, differentiation="backward_difference", noise_std=0.0, seed=0))]
    fn new(
        n: usize,
        sample_time: f64,
        quantization: f64,
        differentiation: &str,
        noise_std: f64,
        seed: u64,
    ) -> PyResult<Self> {
        let differentiation = match differentiation.split_once(':') {
            None if differentiation == "backward_difference" => Differentiation::BackwardDifference,
            Some(("low_pass", hz)) => Differentiation::LowPass {
                cutoff_hz: hz.trim().parse().map_err(|_| PyValueError::new_err(format!("differentiation: cut-off '{hz}' is not a number")))?,
            },
            _ => {
                return Err(PyValueError::new_err(format!(
                    "differentiation = \"{differentiation}\": expected \"backward_difference\" or \"low_pass:<Hz>\""
                )))
            }
        };
        let settings = SensorSettings {
            quantization: vec![quantization; n],
            noise_std: vec![noise_std; n],
            seed,
            differentiation,
            latency: 0,
            torque: TorqueSource::Applied,
        };
        if !(sample_time.is_finite() && sample_time > 0.0) {
            return Err(PyValueError::new_err(format!("sample_time = {sample_time}: must be positive")));
        }
        Ok(Self { sensors: RsSensors::new(settings, n).map_err(value_error)?, dt: sample_time })
    }

    /// The sensors of a scenario file (its `[sensors]`).
    #[staticmethod]
    #[pyo3(signature = (path, set=None))]
    fn from_scenario(path: &str, set: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let l = loaded(Some(path), None, None, overrides(set)?)?;
        let e = embed(&l).map_err(value_error)?;
        Ok(Self { dt: e.sample_time, sensors: e.sensors })
    }

    /// Sample the true positions at `time`: (q, v, a) as the controller sees them; `tau_prev`
    /// is returned by the measurement unchanged (the torque applied in the last period).
    fn measure<'py>(
        &mut self,
        py: Python<'py>,
        time: f64,
        q_true: PyReadonlyArray1<'_, f64>,
        tau_prev: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Vec3<'py>> {
        let m = self
            .sensors
            .measure(
                time,
                q_true.as_slice().map_err(value_error)?,
                tau_prev.as_slice().map_err(value_error)?,
                self.dt,
            )
            .map_err(value_error)?;
        Ok((m.q.as_slice().to_pyarray(py), m.v.as_slice().to_pyarray(py), m.a.as_slice().to_pyarray(py)))
    }

    /// Forget the past samples: the next measurement takes the arm to have been at rest, or,
    /// with `q` and `v`, to be moving at v through q (the next measurement, of the arm at q,
    /// reports v): for a bumpless start on a running robot.
    #[pyo3(signature = (q=None, v=None))]
    fn reset(
        &mut self,
        q: Option<PyReadonlyArray1<'_, f64>>,
        v: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<()> {
        match (q, v) {
            (None, None) => {
                self.sensors.reset();
                Ok(())
            }
            (Some(q), Some(v)) => {
                let (q, v) = (to_vec(&q), to_vec(&v));
                self.sensors.start_moving(&q, &v, self.dt).map_err(value_error)
            }
            _ => Err(PyValueError::new_err("reset: give both q and v (a moving start) or neither")),
        }
    }
}

/// Run a scenario file (`set`: overrides) without writing anything, the GIL released: (summary
/// as JSON text, the log's column names, the log as rows × columns).
#[pyfunction]
#[pyo3(signature = (path, set=None))]
fn run<'py>(
    py: Python<'py>,
    path: &str,
    set: Option<&Bound<'_, PyDict>>,
) -> PyResult<(String, Vec<String>, Bound<'py, PyArray2<f64>>)> {
    let l = loaded(Some(path), None, None, overrides(set)?)?;
    let (summary, log) =
        py.allow_threads(|| tdectl_experiments::run_scenario_with_log(&l)).map_err(value_error)?;
    let json = serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let cols: Vec<String> = log.columns().to_vec();
    let rows = log.len();
    let columns: Vec<&[f64]> = cols.iter().map(|c| log.column(c).unwrap_or(&[])).collect();
    let mut data = Vec::with_capacity(rows * cols.len());
    for r in 0..rows {
        for c in &columns {
            data.push(c.get(r).copied().unwrap_or(f64::NAN));
        }
    }
    let arr = numpy::PyArray1::from_vec(py, data).reshape([rows, cols.len()]).map_err(value_error)?;
    Ok((json, cols, arr))
}

/// Drive a scenario on a Franka robot at `host` (`tdectl drive`), writing its outputs into `out`,
/// the GIL released: the summary as JSON text. Bad input is ValueError; the robot, the
/// connection or a refused start are RuntimeError. A run that failed on the robot (watchdog, a
/// reflex, a protocol error) returns its summary with that status.
#[pyfunction]
#[pyo3(signature = (path, host, out, set=None, plots=false, state_timeout_ms=None, start_tolerance=None, rest_velocity=None, torque_rate=None, ramp_time=None, max_missed_commands=None, velocity=None, recover=false))]
#[allow(clippy::too_many_arguments)]
fn drive(
    py: Python<'_>,
    path: &str,
    host: &str,
    out: &str,
    set: Option<&Bound<'_, PyDict>>,
    plots: bool,
    state_timeout_ms: Option<f64>,
    start_tolerance: Option<f64>,
    rest_velocity: Option<f64>,
    torque_rate: Option<f64>,
    ramp_time: Option<f64>,
    max_missed_commands: Option<usize>,
    velocity: Option<&str>,
    recover: bool,
) -> PyResult<String> {
    use tdectl_experiments::{DriveOptions, DriveSettings, VelocitySource};
    let l = loaded(Some(path), None, None, overrides(set)?)?;
    let d = DriveSettings::default();
    let velocity = match velocity {
        None | Some("robot") => VelocitySource::Robot,
        Some("difference") => VelocitySource::Difference,
        Some(v) => {
            return Err(PyValueError::new_err(format!(
                "velocity = {v:?}: must be \"robot\" or \"difference\""
            )))
        }
    };
    let settings = DriveSettings {
        state_timeout_ms: state_timeout_ms.unwrap_or(d.state_timeout_ms),
        start_tolerance: start_tolerance.unwrap_or(d.start_tolerance),
        rest_velocity: rest_velocity.unwrap_or(d.rest_velocity),
        torque_rate: torque_rate.unwrap_or(d.torque_rate),
        ramp_time: ramp_time.unwrap_or(d.ramp_time),
        max_missed_commands: max_missed_commands.unwrap_or(d.max_missed_commands),
        velocity,
        recover,
    };
    let opts = DriveOptions { host: host.to_string(), out_dir: out.into(), plots, settings };
    let summary = py.allow_threads(|| tdectl_experiments::drive_scenario(&l, &opts)).map_err(|e| {
        if e.is_bad_input() {
            PyValueError::new_err(e.to_string())
        } else {
            PyRuntimeError::new_err(e.to_string())
        }
    })?;
    serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<Controller>()?;
    m.add_class::<Sensors>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(drive, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
