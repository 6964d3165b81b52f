//! The task-space references of Ch. 4: RT1, RT2, RT3 (planar3) and RT4 (iiwa14).
//!
//! The dissertation shows these only as plots (Figs. 4.2, 4.8, 4.16); the shapes, centres, planes,
//! amplitudes and timings below are this project's choices, documented on each type. Start points
//! come from the model's forward kinematics at the stated q0, not from hard-coded numbers.

use super::profile::{min_jerk_in_time, warped_sine, RampWarp};
use super::{finite, param, positive, task_out, write_task, Reference, ReferenceResult};
use nalgebra::{DVector, Matrix3, Vector3};
use std::f64::consts::{FRAC_PI_2, TAU};
use tdectl_control::{ReferenceSample, TaskKind, TaskTarget};
use tdectl_model::spatial::rotation_log;
use tdectl_model::{forward_kinematics, frame_placement, robots, Data, Model};

/// A rest-to-rest arc: p = c + r (cos θ e₁ + sin θ e₂), θ = θ₀ + Δθ s((t − t₀)/D) with the
/// minimum-jerk law s (so p, ṗ, p̈ are continuous and ṗ = p̈ = 0 at both ends).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Arc {
    pub(crate) t0: f64,
    pub(crate) duration: f64,
    pub(crate) centre: Vector3<f64>,
    pub(crate) e1: Vector3<f64>,
    pub(crate) e2: Vector3<f64>,
    pub(crate) radius: f64,
    pub(crate) theta0: f64,
    pub(crate) sweep: f64,
}

impl Arc {
    pub(crate) fn eval(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let (s, ds, dds) = min_jerk_in_time(t, self.t0, self.duration);
        let theta = self.theta0 + self.sweep * s;
        let (w, alpha) = (self.sweep * ds, self.sweep * dds);
        let (sn, cs) = theta.sin_cos();
        let radial = self.e1 * cs + self.e2 * sn;
        let tangent = self.e2 * cs - self.e1 * sn;
        let p = self.centre + radial * self.radius;
        let v = tangent * (self.radius * w);
        let a = tangent * (self.radius * alpha) - radial * (self.radius * w * w);
        (p, v, a)
    }
}

fn position_task(name: &str, frame: &str, axes: &[usize], level: usize) -> TaskTarget {
    let d = axes.len();
    TaskTarget {
        name: name.into(),
        kind: TaskKind::Position { frame: frame.into(), axes: axes.to_vec() },
        level,
        x: DVector::zeros(d),
        v: DVector::zeros(d),
        a: DVector::zeros(d),
    }
}

fn joint_task(name: &str, joint: usize, level: usize) -> TaskTarget {
    TaskTarget {
        name: name.into(),
        kind: TaskKind::Joint { joints: vec![joint] },
        level,
        x: DVector::zeros(1),
        v: DVector::zeros(1),
        a: DVector::zeros(1),
    }
}

/// Forward kinematics of one frame at q: (origin, rotation).
fn frame_pose(model: &Model, frame: &str, q: &[f64]) -> ReferenceResult<(Vector3<f64>, Matrix3<f64>)> {
    let mut data = Data::new(model);
    forward_kinematics(model, &mut data, q)?;
    let pose = frame_placement(model, &data, model.frame_id(frame)?)?;
    Ok((pose.translation, pose.rotation))
}

/// Start configuration: finite and inside the model's position limits.
fn check_q0(model: &Model, q0: &[f64]) -> ReferenceResult<()> {
    for (i, ((lo, hi), &q)) in model.position_limits().zip(q0).enumerate() {
        let q = finite(&format!("q0[{i}]"), q)?;
        if q < lo || q > hi {
            return Err(param(format!("q0[{i}]"), q, format!("outside the joint limits [{lo}, {hi}]")));
        }
    }
    Ok(())
}

/// q1 = q1₀ + A sin(2π φ(t)/T) must stay inside joint 1's limits.
fn check_q1_sweep(model: &Model, q10: f64, amplitude: f64) -> ReferenceResult<()> {
    let (lo, hi) = model.position_limits().next().unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    if q10 - amplitude.abs() < lo || q10 + amplitude.abs() > hi {
        return Err(param(
            "q1_amplitude",
            amplitude,
            format!("q1 would leave joint 1's limits [{lo}, {hi}] from its start {q10}"),
        ));
    }
    Ok(())
}

/// Parameters of [`PlanarCircle`] (RT1 and RT2 are two instances).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarCircleParams {
    /// Start configuration q0, rad.
    pub q0: [f64; 3],
    /// Circle centre minus the start `ee` point (x, y), m; its norm is the radius.
    pub centre_offset: [f64; 2],
    /// Time for the one turn, rest to rest, s (the run's duration).
    pub duration: f64,
    /// Direction of travel seen from +z.
    pub counterclockwise: bool,
    /// A of the level-2 reference q1 = q1₀ + A sin(2π φ(t)/T), rad (signed).
    pub q1_amplitude: f64,
    /// T of the q1 reference, s.
    pub q1_period: f64,
    /// Start-up ramp of the q1 reference's time warp, s.
    pub ramp: f64,
}

impl PlanarCircleParams {
    /// RT1: q1 amplitude −5°, which never conflicts with the circle.
    pub fn rt1() -> Self {
        Self {
            q0: [0.0, FRAC_PI_2, -FRAC_PI_2],
            centre_offset: [-0.1, 0.0],
            duration: 10.0,
            counterclockwise: true,
            q1_amplitude: -5f64.to_radians(),
            q1_period: 10.0,
            ramp: 1.0,
        }
    }

    /// RT2: as RT1 with q1 amplitude −45°, out of reach of the circle (levels conflict) for
    /// t ≈ 1.8–4.1 s.
    pub fn rt2() -> Self {
        Self { q1_amplitude: -45f64.to_radians(), ..Self::rt1() }
    }
}

/// planar3 `ee` on a circle through its start point (level 1, `ee` position axes [x, y]) and a q1
/// reference (level 2) — the shape shared by RT1 and RT2 (Fig. 4.2).
///
/// The circle is one turn, counter-clockwise by default, timed rest-to-rest by the minimum-jerk law
/// on the arc angle over `duration`, then held at the start point. The q1 reference is a sinusoid
/// started at rest by the same time warp as [`super::JointSinusoid`].
#[derive(Clone, Debug)]
pub struct PlanarCircle {
    params: PlanarCircleParams,
    arc: Arc,
    start: Vector3<f64>,
    warp: RampWarp,
    label: &'static str,
}

impl PlanarCircle {
    /// On planar3 (`tdectl_model::robots::load("planar3")`): checks that the numbers are finite,
    /// durations positive, the radius non-zero, q0 and the q1 sweep inside the joint limits and the
    /// circle inside the reach.
    pub fn new(params: PlanarCircleParams) -> ReferenceResult<Self> {
        Self::build(params, "planar circle")
    }

    fn build(params: PlanarCircleParams, label: &'static str) -> ReferenceResult<Self> {
        let model = robots::load("planar3")?;
        check_q0(&model, &params.q0)?;
        let [ox, oy] = params.centre_offset;
        finite("centre_offset[0]", ox)?;
        finite("centre_offset[1]", oy)?;
        let radius = ox.hypot(oy);
        if radius <= 1e-6 {
            return Err(param(
                "centre_offset",
                params.centre_offset,
                "the radius (its norm) must be positive",
            ));
        }
        positive("duration", params.duration)?;
        finite("q1_amplitude", params.q1_amplitude)?;
        positive("q1_period", params.q1_period)?;
        positive("ramp", params.ramp)?;
        check_q1_sweep(&model, params.q0[0], params.q1_amplitude)?;
        let (start, _) = frame_pose(&model, "ee", &params.q0)?;
        let (straight, _) = frame_pose(&model, "ee", &[0.0; 3])?;
        let reach = straight.xy().norm();
        let centre = start + Vector3::new(ox, oy, 0.0);
        if centre.xy().norm() + radius > reach {
            return Err(param(
                "centre_offset",
                params.centre_offset,
                format!("the circle leaves the reach ({reach} m) of the arm"),
            ));
        }
        let arc = Arc {
            t0: 0.0,
            duration: params.duration,
            centre,
            e1: Vector3::x(),
            e2: Vector3::y(),
            radius,
            theta0: (-oy).atan2(-ox),
            sweep: if params.counterclockwise { TAU } else { -TAU },
        };
        Ok(Self { params, arc, start, warp: RampWarp { ramp: params.ramp }, label })
    }

    /// The parameters.
    pub fn params(&self) -> &PlanarCircleParams {
        &self.params
    }

    /// The `ee` position at q0 (forward kinematics), m.
    pub fn start_point(&self) -> Vector3<f64> {
        self.start
    }

    /// Circle centre, m.
    pub fn centre(&self) -> Vector3<f64> {
        self.arc.centre
    }

    /// Circle radius, m.
    pub fn radius(&self) -> f64 {
        self.arc.radius
    }

    /// Length of the run (one turn), s.
    pub fn duration(&self) -> f64 {
        self.params.duration
    }
}

/// The planar3 task layout of RT1–RT3: level 1 `ee` [x, y], level 2 q1.
fn planar_template() -> ReferenceSample {
    ReferenceSample {
        time: 0.0,
        joint: None,
        tasks: vec![position_task("ee_xy", "ee", &[0, 1], 1), joint_task("q1", 0, 2)],
        preview: Vec::new(),
    }
}

impl Reference for PlanarCircle {
    fn template(&self) -> ReferenceSample {
        planar_template()
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        task_out(out, &[2, 1], t, || self.template());
        let (p, v, a) = self.arc.eval(t);
        let omega = TAU / self.params.q1_period;
        let (q, qd, qdd) = warped_sine(self.params.q0[0], self.params.q1_amplitude, omega, self.warp.eval(t));
        if let [ee, q1] = out.tasks.as_mut_slice() {
            write_task(ee, &[p.x, p.y], &[v.x, v.y], &[a.x, a.y]);
            write_task(q1, &[q], &[qd], &[qdd]);
        }
    }

    fn describe(&self) -> String {
        let c = self.arc.centre;
        format!(
            "{} (planar3, q0 = [{:.1}, {:.1}, {:.1}]°): L1 ee_xy circle r = {:.3} m about ({:.3}, {:.3}) m, one {} turn in {} s (minimum jerk); L2 q1 = {:.1}° + {:.1}° sin(2π φ(t)/{} s)",
            self.label,
            self.params.q0[0].to_degrees(),
            self.params.q0[1].to_degrees(),
            self.params.q0[2].to_degrees(),
            self.arc.radius,
            c.x,
            c.y,
            if self.params.counterclockwise { "counter-clockwise" } else { "clockwise" },
            self.params.duration,
            self.params.q0[0].to_degrees(),
            self.params.q1_amplitude.to_degrees(),
            self.params.q1_period
        )
    }
}

macro_rules! planar_circle_newtype {
    ($(#[$doc:meta])* $name:ident, $params:ident, $label:literal) => {
        $(#[$doc])*
        #[derive(Clone, Debug)]
        pub struct $name(PlanarCircle);

        impl $name {
            #[doc = concat!("With [`PlanarCircleParams::", stringify!($params), "`].")]
            pub fn new() -> ReferenceResult<Self> {
                Self::with_params(PlanarCircleParams::$params())
            }

            /// With other parameters (checked as in [`PlanarCircle::new`]).
            pub fn with_params(params: PlanarCircleParams) -> ReferenceResult<Self> {
                Ok(Self(PlanarCircle::build(params, $label)?))
            }

            /// The underlying circle reference (parameters, start point, centre).
            pub fn circle(&self) -> &PlanarCircle {
                &self.0
            }
        }

        impl Reference for $name {
            fn template(&self) -> ReferenceSample {
                self.0.template()
            }
            fn sample(&self, t: f64, out: &mut ReferenceSample) {
                self.0.sample(t, out)
            }
            fn describe(&self) -> String {
                self.0.describe()
            }
        }
    };
}

planar_circle_newtype!(
    /// RT1 (Fig. 4.2; Ch. 4 Scenario 1), planar3 from q0 = [0, 90, −90]° (`ee` at (0.6, 0.3) m).
    /// Chosen here: level 1 `ee` [x, y] on a circle of radius 0.1 m about (0.5, 0.3) m — the start
    /// point is its rightmost point — one counter-clockwise turn in 10 s, minimum-jerk on the arc
    /// angle (rest to rest); level 2 q1 = −5° sin(2π φ(t)/10 s) (warped to start at rest), small
    /// enough never to conflict with level 1. Run for 10 s.
    Rt1,
    rt1,
    "RT1"
);

planar_circle_newtype!(
    /// RT2 (Fig. 4.2; Ch. 4 Scenario 2): RT1's circle with a large q1 reference,
    /// q1 = −45° sin(2π φ(t)/10 s). From t ≈ 1.8 s to 4.1 s the q1 target is out of reach of the
    /// arm with its `ee` on the circle (the levels conflict; the dissertation reports conflict for
    /// t ∈ [3.2, 6] s with its unpublished reference). Run for 10 s.
    Rt2,
    rt2,
    "RT2"
);

/// Parameters of [`Rt3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rt3Params {
    /// Radii of the first and second circle, m (first > second > 0, first < half the reach).
    pub radii: [f64; 2],
    /// Time on each circle, s.
    pub segment_duration: f64,
}

impl Default for Rt3Params {
    /// Radii 0.2 m and 0.1 m, 8 s per circle.
    fn default() -> Self {
        Self { radii: [0.2, 0.1], segment_duration: 8.0 }
    }
}

/// RT3 (Fig. 4.8; Ch. 4 Scenario 2, kinematic singularity), planar3 from q0 = 0 (the straight
/// arm, `ee` at (0.9, 0) m). Chosen here: level 1 `ee` [x, y] on two internally tangent circles
/// that touch at the straight-arm point, radii 0.2 m (centre (0.7, 0)) and 0.1 m (centre (0.8, 0));
/// the first counter-clockwise over [0, 8] s, the second clockwise over [8, 16] s, each rest to rest
/// (minimum jerk on the arc angle), so the target is the straight arm at rest at t = 0, 8, 16 s;
/// held after 16 s. Level 2: q1 = atan2(y, x) of the `ee` target (the direction of the target seen
/// from the base): 0 at the straight-arm instants and always consistent with level 1. Run for 16 s.
#[derive(Clone, Debug)]
pub struct Rt3 {
    params: Rt3Params,
    arcs: [Arc; 2],
    straight: Vector3<f64>,
}

impl Rt3 {
    /// With [`Rt3Params::default`].
    pub fn new() -> ReferenceResult<Self> {
        Self::with_params(Rt3Params::default())
    }

    /// Checks 0 < `radii[1]` < `radii[0]` < reach/2 and a positive segment duration.
    pub fn with_params(params: Rt3Params) -> ReferenceResult<Self> {
        let model = robots::load("planar3")?;
        let (straight, _) = frame_pose(&model, "ee", &[0.0; 3])?;
        let reach = straight.xy().norm();
        let [r1, r2] = params.radii;
        positive("radii[0]", r1)?;
        positive("radii[1]", r2)?;
        if r1 >= 0.5 * reach {
            return Err(param("radii[0]", r1, format!("must be below half the reach ({} m)", 0.5 * reach)));
        }
        if r2 >= r1 {
            return Err(param("radii[1]", r2, format!("must be smaller than radii[0] = {r1}")));
        }
        let d = positive("segment_duration", params.segment_duration)?;
        let e1 = Vector3::new(straight.x, straight.y, 0.0) / reach;
        let e2 = Vector3::z().cross(&e1);
        let arc = |r: f64, t0: f64, sweep: f64| Arc {
            t0,
            duration: d,
            centre: straight - e1 * r,
            e1,
            e2,
            radius: r,
            theta0: 0.0,
            sweep,
        };
        Ok(Self { params, arcs: [arc(r1, 0.0, TAU), arc(r2, d, -TAU)], straight })
    }

    /// The parameters.
    pub fn params(&self) -> &Rt3Params {
        &self.params
    }

    /// The straight-arm `ee` point (forward kinematics at q = 0), where the circles touch, m.
    pub fn tangent_point(&self) -> Vector3<f64> {
        self.straight
    }

    /// Circle centres, m.
    pub fn centres(&self) -> [Vector3<f64>; 2] {
        [self.arcs[0].centre, self.arcs[1].centre]
    }

    /// Length of the run (both circles), s.
    pub fn duration(&self) -> f64 {
        2.0 * self.params.segment_duration
    }
}

impl Reference for Rt3 {
    fn template(&self) -> ReferenceSample {
        planar_template()
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        task_out(out, &[2, 1], t, || self.template());
        let arc = if t < self.params.segment_duration { &self.arcs[0] } else { &self.arcs[1] };
        let (p, v, a) = arc.eval(t);
        // q1 = atan2(y, x) and its derivatives.
        let rho2 = p.x * p.x + p.y * p.y;
        let cross = p.x * v.y - p.y * v.x;
        let q = p.y.atan2(p.x);
        let qd = cross / rho2;
        let qdd = (p.x * a.y - p.y * a.x) / rho2 - 2.0 * cross * (p.x * v.x + p.y * v.y) / (rho2 * rho2);
        if let [ee, q1] = out.tasks.as_mut_slice() {
            write_task(ee, &[p.x, p.y], &[v.x, v.y], &[a.x, a.y]);
            write_task(q1, &[q], &[qd], &[qdd]);
        }
    }

    fn describe(&self) -> String {
        let [c1, c2] = self.centres();
        format!(
            "RT3 (planar3, q0 = 0): L1 ee_xy on circles r = {} m about ({:.3}, {:.3}) m (counter-clockwise, [0, {d}] s) and r = {} m about ({:.3}, {:.3}) m (clockwise, [{d}, {}] s), tangent at the straight arm ({:.3}, {:.3}) m, minimum jerk per circle; L2 q1 = atan2(y, x) of the target",
            self.params.radii[0],
            c1.x,
            c1.y,
            self.params.radii[1],
            c2.x,
            c2.y,
            2.0 * self.params.segment_duration,
            self.straight.x,
            self.straight.y,
            d = self.params.segment_duration,
        )
    }
}

/// Parameters of [`Rt4`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rt4Params {
    /// Start configuration q0, rad.
    pub q0: [f64; 7],
    /// Radius of the TCP circle, m.
    pub radius: f64,
    /// Time for the one turn, rest to rest, s (the run's duration).
    pub duration: f64,
    /// A of the level-3 reference q1 = q1₀ + A sin(2π φ(t)/T), rad (signed).
    pub q1_amplitude: f64,
    /// T of the q1 reference, s.
    pub q1_period: f64,
    /// Start-up ramp of the q1 reference's time warp, s.
    pub ramp: f64,
}

impl Default for Rt4Params {
    /// q0 = [0, 60, 0, 60, 0, 0, 0]°, r = 0.1 m, 10 s, A = 90°, T = 10 s, ramp 1 s.
    fn default() -> Self {
        let d = 60f64.to_radians();
        Self {
            q0: [0.0, d, 0.0, d, 0.0, 0.0, 0.0],
            radius: 0.1,
            duration: 10.0,
            q1_amplitude: FRAC_PI_2,
            q1_period: 10.0,
            ramp: 1.0,
        }
    }
}

/// RT4 (Fig. 4.16; Sec. 4.6), iiwa14 from q0 = [0, 60, 0, 60, 0, 0, 0]° (TCP at about
/// (0.364, 0, 1.096) m, tool pointing up). Chosen here: level 1 TCP [x, y, z] on a circle of radius
/// 0.1 m in the horizontal plane through the start TCP, centred 0.1 m from it towards the base axis
/// (the start is the circle's outermost point), one counter-clockwise turn (seen from above) in
/// 10 s, minimum jerk on the arc angle; level 2 hold the start TCP orientation (rotation vector of
/// R(q0), zero velocity and acceleration); level 3 q1 = q1₀ + 90° sin(2π φ(t)/10 s), started at rest
/// by the warp — a 180° sweep that cannot be met while levels 1–2 hold. Run for 10 s.
#[derive(Clone, Debug)]
pub struct Rt4 {
    params: Rt4Params,
    arc: Arc,
    start: Vector3<f64>,
    orientation: Vector3<f64>,
    warp: RampWarp,
}

impl Rt4 {
    /// With [`Rt4Params::default`].
    pub fn new() -> ReferenceResult<Self> {
        Self::with_params(Rt4Params::default())
    }

    /// On iiwa14: checks finite numbers, positive radius and durations, q0 and the q1 sweep inside
    /// the joint limits, and a start TCP off the base axis.
    pub fn with_params(params: Rt4Params) -> ReferenceResult<Self> {
        let model = robots::load("iiwa14")?;
        check_q0(&model, &params.q0)?;
        let radius = positive("radius", params.radius)?;
        positive("duration", params.duration)?;
        finite("q1_amplitude", params.q1_amplitude)?;
        positive("q1_period", params.q1_period)?;
        positive("ramp", params.ramp)?;
        check_q1_sweep(&model, params.q0[0], params.q1_amplitude)?;
        let (start, rotation) = frame_pose(&model, "tcp", &params.q0)?;
        let horizontal = Vector3::new(start.x, start.y, 0.0);
        if horizontal.norm() < radius {
            return Err(param(
                "q0",
                params.q0,
                format!("the start TCP is {} m from the base axis, less than the radius", horizontal.norm()),
            ));
        }
        let e1 = horizontal.normalize();
        let arc = Arc {
            t0: 0.0,
            duration: params.duration,
            centre: start - e1 * radius,
            e1,
            e2: Vector3::z().cross(&e1),
            radius,
            theta0: 0.0,
            sweep: TAU,
        };
        Ok(Self {
            params,
            arc,
            start,
            orientation: rotation_log(&rotation),
            warp: RampWarp { ramp: params.ramp },
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Rt4Params {
        &self.params
    }

    /// TCP position at q0 (forward kinematics), m.
    pub fn start_point(&self) -> Vector3<f64> {
        self.start
    }

    /// TCP orientation at q0 as a rotation vector, the level-2 target.
    pub fn start_orientation(&self) -> Vector3<f64> {
        self.orientation
    }

    /// Circle centre, m.
    pub fn centre(&self) -> Vector3<f64> {
        self.arc.centre
    }

    /// Length of the run (one turn), s.
    pub fn duration(&self) -> f64 {
        self.params.duration
    }
}

impl Reference for Rt4 {
    fn template(&self) -> ReferenceSample {
        let mut orientation = position_task("tcp_rot", "tcp", &[0, 1, 2], 2);
        orientation.kind = TaskKind::Orientation { frame: "tcp".into() };
        ReferenceSample {
            time: 0.0,
            joint: None,
            tasks: vec![position_task("tcp_xyz", "tcp", &[0, 1, 2], 1), orientation, joint_task("q1", 0, 3)],
            preview: Vec::new(),
        }
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        task_out(out, &[3, 3, 1], t, || self.template());
        let (p, v, a) = self.arc.eval(t);
        let omega = TAU / self.params.q1_period;
        let (q, qd, qdd) = warped_sine(self.params.q0[0], self.params.q1_amplitude, omega, self.warp.eval(t));
        if let [pos, rot, q1] = out.tasks.as_mut_slice() {
            write_task(pos, p.as_slice(), v.as_slice(), a.as_slice());
            write_task(rot, self.orientation.as_slice(), &[0.0; 3], &[0.0; 3]);
            write_task(q1, &[q], &[qd], &[qdd]);
        }
    }

    fn describe(&self) -> String {
        let (c, o) = (self.arc.centre, self.orientation);
        format!(
            "RT4 (iiwa14, q0 = {:?}°): L1 tcp_xyz horizontal circle r = {} m about ({:.3}, {:.3}, {:.3}) m, one turn in {} s (minimum jerk); L2 hold tcp orientation ({:.4}, {:.4}, {:.4}) rad; L3 q1 = {:.1}° + {:.1}° sin(2π φ(t)/{} s)",
            self.params.q0.map(|x| (x.to_degrees() * 10.0).round() / 10.0),
            self.arc.radius,
            c.x,
            c.y,
            c.z,
            self.params.duration,
            o.x,
            o.y,
            o.z,
            self.params.q0[0].to_degrees(),
            self.params.q1_amplitude.to_degrees(),
            self.params.q1_period
        )
    }
}
