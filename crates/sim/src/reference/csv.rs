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
        let err = |line: usize, column: String, value: &str, reason: String| ReferenceError::Csv {
            origin: origin.to_string(),
            line,
            column,
            value: value.to_string(),
            reason,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let Some((hline, header)) = lines.next() else {
            return Err(err(1, "1".into(), "", "no header line (expected `t,<joint names>`)".into()));
        };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let col_name = |c: usize| format!("{} ({})", c + 1, cols.get(c).copied().unwrap_or("?"));
        if !cols[0].eq_ignore_ascii_case("t") && !cols[0].eq_ignore_ascii_case("time") {
            return Err(err(hline, "1".into(), cols[0], "the first column must be the time `t`".into()));
        }
        let mut pos: Vec<(&str, usize)> = Vec::new();
        let mut vel: Vec<(&str, usize)> = Vec::new();
        let mut acc: Vec<(&str, usize)> = Vec::new();
        for (c, &name) in cols.iter().enumerate().skip(1) {
            if name.is_empty() {
                return Err(err(hline, format!("{}", c + 1), name, "empty column name".into()));
            }
            if cols[..c].contains(&name) {
                return Err(err(hline, col_name(c), name, "duplicate column name".into()));
            }
            if let Some(rest) = name.strip_prefix("v_") {
                vel.push((rest, c));
            } else if let Some(rest) = name.strip_prefix("a_") {
                acc.push((rest, c));
            } else {
                pos.push((name, c));
            }
        }
        if pos.len() != n {
            return Err(err(
                hline,
                "header".into(),
                header,
                format!("{} position columns, expected {n} (one per joint)", pos.len()),
            ));
        }
        // q0…q{n−1} in any order → index order; any other names → file order.
        let index_of = |name: &str| name.strip_prefix('q').and_then(|k| k.parse::<usize>().ok());
        let mut by_index: Vec<Option<usize>> = vec![None; n];
        let indexed = pos.iter().all(|(name, c)| match index_of(name) {
            Some(k) if k < n && by_index[k].is_none() => {
                by_index[k] = Some(*c);
                true
            }
            _ => false,
        });
        let pos_cols: Vec<usize> = if indexed {
            by_index.iter().flatten().copied().collect()
        } else {
            pos.iter().map(|&(_, c)| c).collect()
        };
        let names: Vec<String> = pos_cols.iter().map(|&c| cols[c].to_string()).collect();
        // Derivative columns, mapped to joints.
        let map_derivatives = |given: &[(&str, usize)],
                               prefix: &str|
         -> ReferenceResult<Option<Vec<usize>>> {
            if given.is_empty() {
                return Ok(None);
            }
            let mut out = vec![usize::MAX; n];
            for &(name, c) in given {
                let Some(j) = names.iter().position(|p| p == name) else {
                    return Err(err(hline, col_name(c), cols[c], format!("no position column '{name}'")));
                };
                out[j] = c;
            }
            if let Some(j) = out.iter().position(|&c| c == usize::MAX) {
                return Err(err(
                    hline,
                    "header".into(),
                    header,
                    format!("{prefix}{} is missing: give {prefix}<name> for every joint or none", names[j]),
                ));
            }
            Ok(Some(out))
        };
        let vel_cols = map_derivatives(&vel, "v_")?;
        let acc_cols = map_derivatives(&acc, "a_")?;
        if vel_cols.is_none() {
            if let Some(&(_, c)) = acc.first() {
                return Err(err(
                    hline,
                    col_name(c),
                    cols[c],
                    "acceleration columns need velocity columns".into(),
                ));
            }
        }

        let (mut times, mut q, mut v, mut a) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (line, l) in lines {
            let fields: Vec<&str> = l.split(',').map(str::trim).collect();
            if fields.len() != cols.len() {
                return Err(err(
                    line,
                    format!("{}", fields.len()),
                    l,
                    format!("{} fields, the header has {}", fields.len(), cols.len()),
                ));
            }
            let cell = |c: usize| -> ReferenceResult<f64> {
                let x: f64 = fields[c]
                    .parse()
                    .map_err(|_| err(line, col_name(c), fields[c], "not a number".into()))?;
                if x.is_finite() {
                    Ok(x)
                } else {
                    Err(err(line, col_name(c), fields[c], "not finite".into()))
                }
            };
            let t = cell(0)?;
            if t < 0.0 {
                return Err(err(line, col_name(0), fields[0], "times must be non-negative".into()));
            }
            if let Some(&prev) = times.last() {
                if t <= prev {
                    return Err(err(
                        line,
                        col_name(0),
                        fields[0],
                        format!("times must be strictly increasing (previous: {prev})"),
                    ));
                }
            }
            times.push(t);
            for &c in &pos_cols {
                q.push(cell(c)?);
            }
            for &c in vel_cols.iter().flatten() {
                v.push(cell(c)?);
            }
            for &c in acc_cols.iter().flatten() {
                a.push(cell(c)?);
            }
        }
        let m = times.len();
        if m < 2 {
            return Err(err(hline, col_name(0), header, format!("{m} samples: needs at least two")));
        }
        let given = match (&vel_cols, &acc_cols) {
            (None, _) => {
                v = vec![0.0; m * n];
                a = vec![0.0; m * n];
                for j in 0..n {
                    let y: Vec<f64> = (0..m).map(|i| q[i * n + j]).collect();
                    let (d1, d2) = natural_cubic_derivatives(&times, &y);
                    for i in 0..m {
                        v[i * n + j] = d1[i];
                        a[i * n + j] = d2[i];
                    }
                }
                Given::Positions
            }
            (Some(_), None) => {
                a = vec![0.0; m * n];
                for i in 1..m - 1 {
                    let dt = times[i + 1] - times[i - 1];
                    for j in 0..n {
                        a[i * n + j] = (v[(i + 1) * n + j] - v[(i - 1) * n + j]) / dt;
                    }
                }
                Given::Velocities
            }
            (Some(_), Some(_)) => Given::Accelerations,
        };
        Ok(Self {
            names,
            spline: QuinticSpline::from_knots(times, n, &q, &v, &a),
            origin: origin.to_string(),
            given,
        })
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
