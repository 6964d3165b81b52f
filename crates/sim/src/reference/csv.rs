//! Joint trajectories read from CSV text.

use super::profile::{natural_cubic_derivatives, QuinticSpline};
use super::{joint_out, joint_template, param, Reference, ReferenceError, ReferenceResult};
use std::path::Path;
use tdectl_control::ReferenceSample;

/// What the file gave besides positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Given {
    Positions,
    Velocities,
    Accelerations,
}

/// A joint trajectory from CSV (a user-supplied reference, e.g. recorded on hardware).
///
/// Format: a header `t,<name>,…` then one row per sample; `t` (or `time`) in s, strictly
/// increasing and non-negative; one position column per joint, named by joint name or `q0…q{n−1}`
/// (a full `q<k>` set is put in index order, otherwise file order is joint order); optional
/// `v_<name>` and `a_<name>` columns for every joint or none. Blank lines and lines starting with
/// `#` are skipped. Interpolation:
/// - positions only: a natural cubic spline per joint (C²; S″ = 0 at both ends), v and a from it;
/// - positions and velocities: quintic Hermite segments through q and v, with accelerations at the
///   samples from central differences of v (zero at the first and last sample);
/// - all three: quintic Hermite segments through q, v and a.
///
/// The result is C² inside the samples. It starts at rest only if the file does (with only
/// positions, the start velocity is the spline's). Before the first sample the first position is
/// held, after the last the last position, both at rest (a file that does not end at rest jumps
/// to rest there).
#[derive(Clone, Debug)]
pub struct CsvTrajectory {
    names: Vec<String>,
    spline: QuinticSpline,
    origin: String,
    given: Given,
}

impl CsvTrajectory {
    /// Read a file for `n` joints; errors name the path, line, column and value.
    pub fn from_path(path: impl AsRef<Path>, n: usize) -> ReferenceResult<Self> {
        let path = path.as_ref();
        let text = tdectl_files::read_to_string(path, tdectl_files::Limit::Csv)
            .map_err(|source| ReferenceError::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, n, &path.display().to_string())
    }

    /// Parse CSV text for `n` joints; errors name the line, column and value.
    pub fn from_str(text: &str, n: usize) -> ReferenceResult<Self> {
        Self::parse(text, n, "<text>")
    }

    /// The interpolating spline (for task references built on it).
    pub(crate) fn spline(&self) -> &QuinticSpline {
        &self.spline
    }

    /// The path or `<text>` it was read from.
    pub(crate) fn origin(&self) -> &str {
        &self.origin
    }

    /// Position column names, in joint order.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Sample times, s.
    pub fn times(&self) -> &[f64] {
        self.spline.times()
    }

    /// Time of the last sample, s.
    pub fn duration(&self) -> f64 {
        self.spline.times().last().copied().unwrap_or(0.0)
    }

    fn parse(text: &str, n: usize, origin: &str) -> ReferenceResult<Self> {
        if n == 0 {
            return Err(param("n", n, "needs at least one joint"));
        }
        let err = Errors { origin };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let header = Header::parse(lines.next(), n, &err)?;
        let mut samples = Samples::read(lines, &header, &err)?;
        let m = samples.times.len();
        if m < 2 {
            return Err(err.at(
                header.line,
                header.column_name(0),
                header.text,
                format!("{m} samples: needs at least two"),
            ));
        }
        let given = samples.fill_derivatives(n, header.vel_cols.is_some(), header.acc_cols.is_some());
        let Samples { times, q, v, a } = samples;
        Ok(Self {
            names: header.names,
            spline: QuinticSpline::from_knots(times, n, &q, &v, &a),
            origin: origin.to_string(),
            given,
        })
    }
}

/// Makes the parse errors, all naming the file (or `<text>`).
struct Errors<'o> {
    origin: &'o str,
}

impl Errors<'_> {
    fn at(&self, line: usize, column: String, value: &str, reason: String) -> ReferenceError {
        ReferenceError::Csv {
            origin: self.origin.to_string(),
            line,
            column,
            value: value.to_string(),
            reason,
        }
    }
}

/// The checked header: which column holds what, in joint order.
struct Header<'t> {
    /// Its line number.
    line: usize,
    /// The line as written.
    text: &'t str,
    /// The column names.
    cols: Vec<&'t str>,
    /// Position column names, in joint order.
    names: Vec<String>,
    /// Position columns, in joint order.
    pos_cols: Vec<usize>,
    /// Velocity and acceleration columns in joint order, if given.
    vel_cols: Option<Vec<usize>>,
    acc_cols: Option<Vec<usize>>,
}

impl<'t> Header<'t> {
    /// Check the header line `first` (`None`: the text has none) for `n` joints.
    fn parse(first: Option<(usize, &'t str)>, n: usize, err: &Errors) -> ReferenceResult<Self> {
        let Some((hline, header)) = first else {
            return Err(err.at(1, "1".into(), "", "no header line (expected `t,<joint names>`)".into()));
        };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if !cols[0].eq_ignore_ascii_case("t") && !cols[0].eq_ignore_ascii_case("time") {
            return Err(err.at(hline, "1".into(), cols[0], "the first column must be the time `t`".into()));
        }
        let (pos, vel, acc) = classify_columns(&cols, hline, err)?;
        if pos.len() != n {
            return Err(err.at(
                hline,
                "header".into(),
                header,
                format!("{} position columns, expected {n} (one per joint)", pos.len()),
            ));
        }
        let pos_cols = joint_order(&pos, n);
        let names: Vec<String> = pos_cols.iter().map(|&c| cols[c].to_string()).collect();
        let mut h = Self { line: hline, text: header, cols, names, pos_cols, vel_cols: None, acc_cols: None };
        h.vel_cols = h.derivative_columns(&vel, "v_", err)?;
        h.acc_cols = h.derivative_columns(&acc, "a_", err)?;
        if h.vel_cols.is_none() {
            if let Some(&(_, c)) = acc.first() {
                return Err(err.at(
                    hline,
                    h.column_name(c),
                    h.cols[c],
                    "acceleration columns need velocity columns".into(),
                ));
            }
        }
        Ok(h)
    }

    /// "k (name)" of the 0-based column `c`, as errors name it.
    fn column_name(&self, c: usize) -> String {
        format!("{} ({})", c + 1, self.cols.get(c).copied().unwrap_or("?"))
    }

    /// The `prefix`<name> columns `given` mapped to joints: none, or one for every joint.
    fn derivative_columns(
        &self,
        given: &[(&str, usize)],
        prefix: &str,
        err: &Errors,
    ) -> ReferenceResult<Option<Vec<usize>>> {
        if given.is_empty() {
            return Ok(None);
        }
        let n = self.names.len();
        let mut out = vec![usize::MAX; n];
        for &(name, c) in given {
            let Some(j) = self.names.iter().position(|p| p == name) else {
                return Err(err.at(
                    self.line,
                    self.column_name(c),
                    self.cols[c],
                    format!("no position column '{name}'"),
                ));
            };
            out[j] = c;
        }
        if let Some(j) = out.iter().position(|&c| c == usize::MAX) {
            return Err(err.at(
                self.line,
                "header".into(),
                self.text,
                format!("{prefix}{} is missing: give {prefix}<name> for every joint or none", self.names[j]),
            ));
        }
        Ok(Some(out))
    }
}

/// Column (name, index) lists after the time column: positions, `v_<name>`, `a_<name>` (names
/// without the prefix). Errors for an empty or repeated name.
#[allow(clippy::type_complexity)]
fn classify_columns<'t>(
    cols: &[&'t str],
    hline: usize,
    err: &Errors,
) -> ReferenceResult<(Vec<(&'t str, usize)>, Vec<(&'t str, usize)>, Vec<(&'t str, usize)>)> {
    let col_name = |c: usize| format!("{} ({})", c + 1, cols.get(c).copied().unwrap_or("?"));
    let mut pos: Vec<(&str, usize)> = Vec::new();
    let mut vel: Vec<(&str, usize)> = Vec::new();
    let mut acc: Vec<(&str, usize)> = Vec::new();
    for (c, &name) in cols.iter().enumerate().skip(1) {
        if name.is_empty() {
            return Err(err.at(hline, format!("{}", c + 1), name, "empty column name".into()));
        }
        if cols[..c].contains(&name) {
            return Err(err.at(hline, col_name(c), name, "duplicate column name".into()));
        }
        if let Some(rest) = name.strip_prefix("v_") {
            vel.push((rest, c));
        } else if let Some(rest) = name.strip_prefix("a_") {
            acc.push((rest, c));
        } else {
            pos.push((name, c));
        }
    }
    Ok((pos, vel, acc))
}

/// The `n` position columns in joint order: q0…q{n−1} in any order → index order; any other
/// names → file order.
fn joint_order(pos: &[(&str, usize)], n: usize) -> Vec<usize> {
    let index_of = |name: &str| name.strip_prefix('q').and_then(|k| k.parse::<usize>().ok());
    let mut by_index: Vec<Option<usize>> = vec![None; n];
    let indexed = pos.iter().all(|(name, c)| match index_of(name) {
        Some(k) if k < n && by_index[k].is_none() => {
            by_index[k] = Some(*c);
            true
        }
        _ => false,
    });
    if indexed {
        by_index.iter().flatten().copied().collect()
    } else {
        pos.iter().map(|&(_, c)| c).collect()
    }
}

/// The samples, sample-major (`q[i·n + j]` is joint j at sample i).
struct Samples {
    times: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
}

impl Samples {
    /// Read the data rows: as many fields as the header, finite numbers, times non-negative and
    /// strictly increasing.
    fn read<'t>(
        lines: impl Iterator<Item = (usize, &'t str)>,
        header: &Header,
        err: &Errors,
    ) -> ReferenceResult<Self> {
        let cols = &header.cols;
        let col_name = |c: usize| header.column_name(c);
        let (mut times, mut q, mut v, mut a) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (line, l) in lines {
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if fields.len() != cols.len() {
                return Err(err.at(
                    line,
                    format!("{}", fields.len()),
                    l,
                    format!("{} fields, the header has {}", fields.len(), cols.len()),
                ));
            }
            let cell = |c: usize| -> ReferenceResult<f64> {
                let x: f64 = fields[c]
                    .parse()
                    .map_err(|_| err.at(line, col_name(c), fields[c], "not a number".into()))?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(err.at(line, col_name(c), fields[c], "not finite".into()))
                }
            };
            let t = cell(0)?;
            if t < 0.0 {
                return Err(err.at(line, col_name(0), fields[0], "times must be non-negative".into()));
            }
            if let Some(&prev) = times.last() {
                if t <= prev {
                    return Err(err.at(
                        line,
                        col_name(0),
                        fields[0],
                        format!("times must be strictly increasing (previous: {prev})"),
                    ));
                }
            }
            times.push(t);
            for &c in &header.pos_cols {
                q.push(cell(c)?);
            }
            for &c in header.vel_cols.iter().flatten() {
                v.push(cell(c)?);
            }
            for &c in header.acc_cols.iter().flatten() {
                a.push(cell(c)?);
            }
        }
        Ok(Self { times, q, v, a })
    }

    /// Fill what the file did not give (`n` joints, at least two samples): with positions only, v
    /// and a from a natural cubic spline per joint; with velocities, a from central differences of
    /// v (zero at the first and last sample).
    fn fill_derivatives(&mut self, n: usize, velocities: bool, accelerations: bool) -> Given {
        let (times, q, v, a) = (&self.times, &self.q, &mut self.v, &mut self.a);
        let m = times.len();
        match (velocities, accelerations) {
            (false, _) => {
                *v = vec![0.0; m * n];
                *a = vec![0.0; m * n];
                for j in 0..n {
                    let y: Vec<f64> = (0..m).map(|i| q[i * n + j]).collect();
                    let (d1, d2) = natural_cubic_derivatives(times, &y);
                    for i in 0..m {
                        v[i * n + j] = d1[i];
                        a[i * n + j] = d2[i];
                    }
                }
                Given::Positions
            }
            (true, false) => {
                *a = vec![0.0; m * n];
                for i in 1..m - 1 {
                    let dt = times[i + 1] - times[i - 1];
                    for j in 0..n {
                        a[i * n + j] = (v[(i + 1) * n + j] - v[(i - 1) * n + j]) / dt;
                    }
                }
                Given::Velocities
            }
            (true, true) => Given::Accelerations,
        }
    }
}

impl Reference for CsvTrajectory {
    fn template(&self) -> ReferenceSample {
        joint_template(self.spline.dim())
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let Some(j) = joint_out(out, self.spline.dim(), t) else { return };
        self.spline.eval(t, j.q.as_mut_slice(), j.v.as_mut_slice(), j.a.as_mut_slice());
    }

    fn describe(&self) -> String {
        let how = match self.given {
            Given::Positions => "natural cubic spline through the positions",
            Given::Velocities => "quintic Hermite through positions and velocities",
            Given::Accelerations => "quintic Hermite through positions, velocities and accelerations",
        };
        format!(
            "CSV trajectory {} ({} joints: {}), {} samples over [{}, {}] s, {how}",
            self.origin,
            self.names.len(),
            self.names.join(", "),
            self.spline.times().len(),
            self.spline.times()[0],
            self.duration()
        )
    }
}
