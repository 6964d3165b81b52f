//! Joint-space references: a started sinusoid, a set point and waypoints.

use super::profile::{warped_sine, QuinticSpline, RampWarp};
use super::{
    finite_vec, fmt_vec, increasing_times, joint_out, joint_template, param, positive, Reference,
    ReferenceError, ReferenceResult,
};
use std::f64::consts::PI;
use std::str::FromStr;
use tdectl_control::ReferenceSample;

/// Joint sinusoids q = q_c + A·sin(2π·φ(t)/T) — the Ch. 2–3 references (Fig. 2.3; docs/ARCHITECTURE.md:
/// A = [0.5, 0.2, 0.8] rad, q_c = [0, 0, 0.6] rad, T = 5 s).
///
/// Started at rest by the time warp φ: φ̇(t) = s(t/ramp) with the minimum-jerk law s, so
/// φ(0) = φ̇(0) = φ̈(0) = 0, and φ(t) = t − ramp/2 after the ramp (the sinusoid then lags the
/// unwarped one by ramp/2). q, q̇, q̈ (and the jerk) are continuous; q(0) = q_c.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSinusoid {
    center: Vec<f64>,
    amplitude: Vec<f64>,
    period: f64,
    warp: RampWarp,
}

impl JointSinusoid {
    /// `center` q_c and `amplitude` A per joint (rad or m, same length), `period` T > 0 (s),
    /// `ramp` > 0 (s, 1 s in the scenarios).
    pub fn new(center: &[f64], amplitude: &[f64], period: f64, ramp: f64) -> ReferenceResult<Self> {
        let center = finite_vec("center", center, None)?;
        let amplitude = finite_vec("amplitude", amplitude, Some(center.len()))?;
        let period = positive("period", period)?;
        let ramp = positive("ramp", ramp)?;
        Ok(Self { center, amplitude, period, warp: RampWarp { ramp } })
    }

    /// The dissertation's planar3 sinusoids (docs/ARCHITECTURE.md): q_c = [0, 0, 0.6] rad,
    /// A = [0.5, 0.2, 0.8] rad, T = 5 s, ramp 1 s.
    pub fn dissertation_default() -> Self {
        Self {
            center: vec![0.0, 0.0, 0.6],
            amplitude: vec![0.5, 0.2, 0.8],
            period: 5.0,
            warp: RampWarp { ramp: 1.0 },
        }
    }

    /// q_c.
    pub fn center(&self) -> &[f64] {
        &self.center
    }

    /// A.
    pub fn amplitude(&self) -> &[f64] {
        &self.amplitude
    }

    /// T, s.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Start-up ramp, s.
    pub fn ramp(&self) -> f64 {
        self.warp.ramp
    }
}

impl Reference for JointSinusoid {
    fn template(&self) -> ReferenceSample {
        joint_template(self.center.len())
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let Some(j) = joint_out(out, self.center.len(), t) else { return };
        let warp = self.warp.eval(t);
        let omega = 2.0 * PI / self.period;
        for i in 0..self.center.len() {
            let (q, v, a) = warped_sine(self.center[i], self.amplitude[i], omega, warp);
            j.q[i] = q;
            j.v[i] = v;
            j.a[i] = a;
        }
    }

    fn describe(&self) -> String {
        format!(
            "joint sinusoid q_c + A sin(2π φ(t)/T): q_c = {} rad, A = {} rad, T = {} s, ramp {} s",
            fmt_vec(&self.center),
            fmt_vec(&self.amplitude),
            self.period,
            self.warp.ramp
        )
    }
}

/// A constant joint target (zero velocity and acceleration), e.g. a regulation test.
#[derive(Clone, Debug, PartialEq)]
pub struct SetPoint {
    q: Vec<f64>,
}

impl SetPoint {
    /// The target `q` (rad or m), non-empty and finite.
    pub fn new(q: &[f64]) -> ReferenceResult<Self> {
        Ok(Self { q: finite_vec("q", q, None)? })
    }

    /// The target.
    pub fn q(&self) -> &[f64] {
        &self.q
    }
}

impl Reference for SetPoint {
    fn template(&self) -> ReferenceSample {
        let mut s = joint_template(self.q.len());
        self.sample(0.0, &mut s);
        s
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let Some(j) = joint_out(out, self.q.len(), t) else { return };
        for (i, &q) in self.q.iter().enumerate() {
            j.q[i] = q;
            j.v[i] = 0.0;
            j.a[i] = 0.0;
        }
    }

    fn describe(&self) -> String {
        format!("set point q = {} rad", fmt_vec(&self.q))
    }
}

/// How [`JointWaypoints`] moves between waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaypointProfile {
    /// Rest-to-rest minimum-jerk quintic per segment: stops at every waypoint.
    MinimumJerk,
    /// Quintic segments through the waypoints without stopping: the velocity at an interior
    /// waypoint is the finite difference of its neighbours, (q_{i+1} − q_{i−1})/(t_{i+1} − t_{i−1});
    /// zero velocity at the first and last waypoint; zero acceleration at every waypoint.
    Quintic,
}

impl FromStr for WaypointProfile {
    type Err = ReferenceError;

    /// `minimum_jerk` (or `min_jerk`) and `quintic`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "minimum_jerk" | "min_jerk" => Ok(Self::MinimumJerk),
            "quintic" => Ok(Self::Quintic),
            other => Err(param("profile", other, "expected \"minimum_jerk\" or \"quintic\"")),
        }
    }
}

/// Joint waypoints (a generic point-to-point reference, not from the dissertation): before the
/// first time it holds the first waypoint, after the last time the last one, both at rest.
/// Starts at rest (zero velocity and acceleration at every waypoint's start for both profiles).
#[derive(Clone, Debug)]
pub struct JointWaypoints {
    spline: QuinticSpline,
    profile: WaypointProfile,
}

impl JointWaypoints {
    /// `times` (s): at least two, finite, non-negative, strictly increasing; `positions`: one
    /// vector per time, all of the same non-zero length, finite.
    pub fn new<P: AsRef<[f64]>>(
        times: &[f64],
        positions: &[P],
        profile: WaypointProfile,
    ) -> ReferenceResult<Self> {
        let times = increasing_times("times", times, 2)?;
        if positions.len() != times.len() {
            return Err(param(
                "positions",
                format!("{} waypoints", positions.len()),
                format!("needs one waypoint per time ({})", times.len()),
            ));
        }
        let n = positions[0].as_ref().len();
        let mut q = Vec::with_capacity(n * times.len());
        for (i, p) in positions.iter().enumerate() {
            let p = finite_vec(&format!("positions[{i}]"), p.as_ref(), Some(n))?;
            q.extend_from_slice(&p);
        }
        let m = times.len();
        let mut v = vec![0.0; n * m];
        if profile == WaypointProfile::Quintic {
            for i in 1..m - 1 {
                let dt = times[i + 1] - times[i - 1];
                for j in 0..n {
                    v[i * n + j] = (q[(i + 1) * n + j] - q[(i - 1) * n + j]) / dt;
                }
            }
        }
        let a = vec![0.0; n * m];
        Ok(Self { spline: QuinticSpline::from_knots(times, n, &q, &v, &a), profile })
    }

    /// The waypoint times, s.
    pub fn times(&self) -> &[f64] {
        self.spline.times()
    }

    /// Time of the last waypoint, s.
    pub fn duration(&self) -> f64 {
        self.spline.times().last().copied().unwrap_or(0.0)
    }

    /// The profile.
    pub fn profile(&self) -> WaypointProfile {
        self.profile
    }
}

impl Reference for JointWaypoints {
    fn template(&self) -> ReferenceSample {
        joint_template(self.spline.dim())
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let Some(j) = joint_out(out, self.spline.dim(), t) else { return };
        self.spline.eval(t, j.q.as_mut_slice(), j.v.as_mut_slice(), j.a.as_mut_slice());
    }

    fn describe(&self) -> String {
        format!(
            "{} joint waypoints ({:?}) over [{}, {}] s",
            self.spline.times().len(),
            self.profile,
            self.spline.times()[0],
            self.duration()
        )
    }
}
