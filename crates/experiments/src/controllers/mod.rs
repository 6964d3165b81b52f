//! The `[controller]` section of a scenario file, one kind at a time: each kind's parameters
//! (a serde struct whose omitted fields take the dissertation's values) and the code that builds
//! its controller from them live together, by family (`joint`, `predictive`, `task`), and every
//! kind is registered once, in [`kinds!`]'s table below. Adding a controller: its spec and
//! [`ControllerSection`] impl in its family's module, and one line in the table.

mod joint;
mod predictive;
mod task;

pub use joint::{
    AbsSpec, AismcSpec, AsmcKind, AsmcSpec, ComputedTorqueSpec, IbsSpec, PdSpec, TdcSpec, TsmcKind,
};
pub use predictive::{HimpcKind, HimpcSpec, HiqpKind, ImpcSpec};
pub use task::{HqpKind, OsfKind, TaskBaselineSpec, TdeosfKind};

use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::{ScalarOrVec, Scenario};
use serde::{Deserialize, Serialize};
use tdectl_control::abs::nominal_model;
use tdectl_control::rate_limit::{RateLimitConfig, RateLimited};
use tdectl_control::task::Tasks;
use tdectl_control::tde::{InertiaPart, TdeModel, WithTdeModel};
use tdectl_control::tde_inertia::{ModelInertia, ModelInertiaConfig};
use tdectl_control::{Controller, ReferenceSample};
use tdectl_model::Model;

/// Position (lower, upper), velocity and torque limits per joint, resolved from `[limits]` and
/// the URDF.
pub type Limits = (Vec<(f64, f64)>, Vec<f64>, Vec<f64>);

/// What building a controller reads: the scenario, the robot, the limits and the reference's
/// shape (its tasks).
pub struct BuildContext<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The robot (the plant's model; a model-based controller is given its nominal copy).
    pub model: &'a Model,
    /// The resolved limits.
    pub limits: &'a Limits,
    /// The reference's first sample (which tasks, in priority order).
    pub template: &'a ReferenceSample,
    /// With `tde_inertia = "model"`: the model whose M̂(q) realises a TDE controller's
    /// increments in place of M̄.
    pub tde_model: Option<&'a TdeModel>,
    /// On a robot without the dissertation's M̄ (not planar3, planar3_vertical or iiwa14 with
    /// their joint counts), for a TDE controller: the suggested M̄ of [`crate::tde_tuning`] that
    /// an omitted `m_bar`/`g_bar` takes (computed then), or why there is none.
    pub(crate) tde_default: &'a crate::tde_tuning::LazySuggestion<'a>,
}

impl BuildContext<'_> {
    /// ḡ = M̄⁻¹: the scenario's `g_bar`, the dissertation's for its robots, else the inverse of
    /// the suggested M̄ ([`BuildContext::tde_default`]).
    pub(crate) fn g_bar(&self, spec: &Option<ScalarOrVec>) -> ExperimentResult<Vec<f64>> {
        match spec.is_none().then(|| self.suggested("controller.g_bar")).transpose()?.flatten() {
            Some(m) => Ok(m.iter().map(|m| 1.0 / m).collect()),
            None => g_bar(spec, self.scenario, self.nv()),
        }
    }

    /// M̄ of Chapter 4: the scenario's `m_bar`, the dissertation's for its robots, else the
    /// suggested M̄.
    pub(crate) fn m_bar_ch4(&self, spec: &Option<ScalarOrVec>) -> ExperimentResult<Vec<f64>> {
        match spec.is_none().then(|| self.suggested("controller.m_bar")).transpose()?.flatten() {
            Some(m) => Ok(m),
            None => m_bar_ch4(spec, self.scenario, self.nv()),
        }
    }

    /// The suggested M̄ when there is one (marked as used), an error naming `key` when it could
    /// not be found.
    fn suggested(&self, key: &str) -> ExperimentResult<Option<Vec<f64>>> {
        match self.tde_default.get() {
            None => Ok(None),
            Some(Ok(s)) => Ok(Some(s.m_bar.clone())),
            Some(Err(why)) => Err(ExperimentError::Scenario {
                key: key.into(),
                value: "(missing)".into(),
                reason: format!(
                    "no dissertation default for robot '{}', and no suggested M̄: {why}; give it per joint",
                    self.scenario.robot
                ),
            }),
        }
    }

    /// Degrees of freedom.
    pub fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Torque limits, N·m.
    pub fn torque_limit(&self) -> Vec<f64> {
        self.limits.2.clone()
    }

    /// `limits.torque_rate` per joint, N·m/s, if the scenario gives one.
    pub fn torque_rate(&self) -> ExperimentResult<Option<Vec<f64>>> {
        self.scenario
            .limits
            .torque_rate
            .as_ref()
            .map(|v| v.expand("limits.torque_rate", self.nv()))
            .transpose()
    }

    /// The torque-rate limit for a law that takes it as constraints of its own (IMPC, HIMPC):
    /// `limits.torque_rate`, unless M̂(q) realises the plan (`tde_inertia = "model"`), where the
    /// realised command is rate-limited after the law instead.
    pub(crate) fn native_torque_rate(&self) -> ExperimentResult<Option<Vec<f64>>> {
        if self.tde_model.is_some() {
            Ok(None)
        } else {
            self.torque_rate()
        }
    }
}

/// One controller kind's section.
pub trait ControllerSection {
    /// Build the controller's law (every bad value is an error naming its key).
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>>;

    /// Whether the law takes `limits.torque_rate` as constraints of its own
    /// ([`BuildContext::native_torque_rate`]); the others get it clamped after their law.
    fn takes_torque_rate(&self) -> bool {
        false
    }

    /// The controller: its law and, with `limits.torque_rate`, the rate limit — the law's own
    /// constraints where it takes them, else (and when M̂(q) realises a predictive plan)
    /// [`RateLimited`] after the law (diagnostic `rate_clamped`). One place for every kind.
    fn build(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let ctrl = self.build_law(c)?;
        let native = self.takes_torque_rate() && c.tde_model.is_none();
        match c.torque_rate()? {
            Some(rate) if !native => {
                let cfg = RateLimitConfig {
                    torque_rate: rate,
                    sample_time: c.scenario.sample_time,
                    torque_limit: c.torque_limit(),
                };
                Ok(Box::new(RateLimited::new(ctrl, cfg)?))
            }
            _ => Ok(ctrl),
        }
    }

    /// M̄ = ḡ⁻¹ if the controller uses time-delay estimation (the run's TDE stability check),
    /// else `None`.
    fn tde_m_bar(&self, _c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        Ok(None)
    }

    /// The extensions beyond the dissertation this section turns on (ours, docs/beyond.md), one
    /// label each for the summary's `diagnostic_options`; the TDE inertia is labelled apart.
    fn extensions(&self) -> Vec<String> {
        Vec::new()
    }

    /// K_P and K_V per task, if the controller tracks tasks through (4.3): the cost (4.36) uses
    /// the controller's own gains.
    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        (None, None)
    }

    /// The `tde_inertia` and `model` keys of a controller that uses time-delay estimation
    /// (`None` for the others, whose sections have no `tde_inertia` key).
    fn tde_inertia_keys(&self) -> Option<TdeInertiaKeys<'_>> {
        None
    }
}

/// `controller.tde_inertia` (`"constant"`, the dissertation's M̄ and the default, or `"model"`)
/// and, with `"model"`, `controller.model` (`"exact"` or `"nominal"`).
#[derive(Clone, Copy, Debug)]
pub struct TdeInertiaKeys<'a> {
    /// `controller.tde_inertia`.
    pub tde_inertia: &'a Option<String>,
    /// `controller.model`.
    pub model: &'a Option<String>,
    /// `controller.model_scale` (ours).
    pub model_scale: &'a Option<f64>,
    /// `controller.model_armature` (ours).
    pub model_armature: &'a Option<ScalarOrVec>,
}

/// The TDE inertia a scenario asks for: `None` for M̄ (the dissertation's), or the model whose
/// M̂(q) replaces it and its name (`"exact"` or `"nominal"`) — a labelled diagnostic.
pub(crate) fn tde_inertia_model(
    section: &dyn ControllerSection,
    model: &Model,
    seed: u64,
) -> ExperimentResult<Option<(TdeModel, String)>> {
    let Some(keys) = section.tde_inertia_keys() else { return Ok(None) };
    match keys.tde_inertia.as_deref() {
        None | Some("constant") => match keys.model {
            None if keys.model_armature.is_some() => Err(ExperimentError::Scenario {
                key: "controller.model_armature".into(),
                value: format!("{:?}", keys.model_armature),
                reason: "a TDE controller reads `model_armature` only with tde_inertia = \"model\" or \"model_diagonal\"".into(),
            }),
            None if keys.model_scale.is_some() => Err(ExperimentError::Scenario {
                key: "controller.model_scale".into(),
                value: format!("{}", keys.model_scale.unwrap_or_default()),
                reason: "a TDE controller reads `model_scale` only with tde_inertia = \"model\" or \"model_diagonal\"".into(),
            }),
            None => Ok(None),
            Some(m) => Err(ExperimentError::Scenario {
                key: "controller.model".into(),
                value: format!("\"{m}\""),
                reason: "a TDE controller reads `model` only with tde_inertia = \"model\" or \"model_diagonal\"".into(),
            }),
        },
        Some("adaptive") => {
            let armature = keys.model_armature.as_ref().map(|_| "model_armature");
            if let Some(m) = keys.model.as_deref().or(keys.model_scale.map(|_| "model_scale")).or(armature) {
                return Err(ExperimentError::Scenario {
                    key: "controller.tde_inertia".into(),
                    value: "\"adaptive\"".into(),
                    reason: format!("uses no model: drop `{m}`"),
                });
            }
            let part = InertiaPart::Adaptive(tdectl_control::tde_adaptive::AdaptiveSettings::new(model.nv()));
            Ok(Some((TdeModel { model: model.clone(), part }, "adaptive".into())))
        }
        Some(kind @ ("model" | "model_diagonal")) => {
            let which = keys.model.as_deref().unwrap_or("nominal");
            let part = if kind == "model" { InertiaPart::Full } else { InertiaPart::Diagonal };
            let mut m = baseline_model(keys.model, model, seed)?;
            let mut name = if kind == "model" { which.to_string() } else { format!("{which}_diagonal") };
            if let Some(a) = *keys.model_scale {
                if !(a.is_finite() && a > 0.0) {
                    return Err(ExperimentError::Scenario {
                        key: "controller.model_scale".into(),
                        value: format!("{a}"),
                        reason: "must be positive and finite".into(),
                    });
                }
                m = m.scaled(a, a, 1.0, 1.0)?;
                name = format!("{name}_x{a}");
            }
            if let Some(spec) = keys.model_armature {
                add_armature(&mut m, spec)?;
                name = format!("{name}_armature");
            }
            Ok(Some((TdeModel { model: m, part }, name)))
        }
        Some(other) => Err(ExperimentError::Scenario {
            key: "controller.tde_inertia".into(),
            value: format!("\"{other}\""),
            reason: "expected \"constant\" (M̄, the dissertation's), \"model\" (M̂(q) of `model`), \"model_diagonal\" (its diagonal) or \"adaptive\" (M̄ estimated online)".into(),
        }),
    }
}

/// `controller.model_armature`: rotor inertia added to each joint of the nominal model `m`.
fn add_armature(m: &mut Model, spec: &ScalarOrVec) -> ExperimentResult<()> {
    let key = "controller.model_armature";
    for (i, a) in spec.expand(key, m.nv())?.into_iter().enumerate() {
        if !(a.is_finite() && a >= 0.0) {
            return Err(ExperimentError::Scenario {
                key: format!("{key}[{i}]"),
                value: format!("{a}"),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        let a0 = m.joints()[i].armature;
        m.set_armature(i, a0 + a)?;
    }
    Ok(())
}

/// How the summary names the option: with the exact or the scaled nominal model a diagnostic;
/// with a perturbed model (a user's identified URDF) the labelled extension of docs/beyond.md.
pub(crate) fn tde_inertia_label(which: &str) -> String {
    if which == "adaptive" {
        return "controller.tde_inertia = \"adaptive\": M̄ estimated online from the increments (RLS, projected), an extension (ours, docs/beyond.md), not the dissertation's method".into();
    }
    let (rest, scale) = match which.split_once("_x") {
        Some((r, a)) => (r, format!(" × {a}")),
        None => (which, String::new()),
    };
    let (model, part) = match rest.strip_suffix("_diagonal") {
        Some(m) => (m, "its diagonal, "),
        None => (rest, ""),
    };
    let kind = if part.is_empty() { "model" } else { "model_diagonal" };
    let what = if model == "perturbed" {
        "configuration-aware TDE, an extension (ours, docs/beyond.md)"
    } else {
        "a diagnostic"
    };
    format!(
        "controller.tde_inertia = \"{kind}\" (model = \"{model}\"): M̂(q){scale} {part}in place of M̄, {what}, not the dissertation's method"
    )
}

impl BuildContext<'_> {
    /// A TDE controller that computes v itself, with M̂(q) realising it when asked.
    pub(crate) fn tde_boxed<C: Controller + WithTdeModel + 'static>(
        &self,
        ctrl: C,
    ) -> ExperimentResult<Box<dyn Controller>> {
        Ok(match self.tde_model {
            Some(m) => Box::new(ctrl.with_tde_model(m.clone())?),
            None => Box::new(ctrl),
        })
    }

    /// A predictive TDE controller built with `g_bar`, wrapped when M̂(q) should realise its
    /// plan.
    pub(crate) fn tde_wrapped(
        &self,
        ctrl: Box<dyn Controller>,
        g_bar: Vec<f64>,
    ) -> ExperimentResult<Box<dyn Controller>> {
        Ok(match self.tde_model {
            Some(m) => {
                let cfg = ModelInertiaConfig { g_bar, torque_limit: self.torque_limit() };
                Box::new(ModelInertia::new(ctrl, m.clone(), cfg)?)
            }
            None => ctrl,
        })
    }
}

/// The table of controller kinds: `Variant(Spec) = "kind"`, one line each.
macro_rules! kinds {
    ($($(#[$doc:meta])* $variant:ident($spec:ty) = $name:literal,)*) => {
        /// The controller and its parameters (`kind = "…"` picks the row of the table).
        #[derive(Clone, Debug, Deserialize, Serialize)]
        #[serde(tag = "kind", deny_unknown_fields)]
        pub enum ControllerSpec {
            $($(#[$doc])* #[serde(rename = $name)] $variant($spec),)*
        }

        impl ControllerSpec {
            /// The kind's section (builder and properties).
            pub fn section(&self) -> &dyn ControllerSection {
                match self {
                    $(Self::$variant(s) => s,)*
                }
            }

            /// The kind's name in scenario files.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(Self::$variant(_) => $name,)*
                }
            }

            /// Every kind, in the table's order.
            pub const KINDS: &'static [&'static str] = &[$($name),*];
        }
    };
}

kinds! {
    /// Joint PD (a test controller, not from the dissertation).
    Pd(PdSpec) = "pd",
    /// IBS (2.1)–(2.3).
    Ibs(IbsSpec) = "ibs",
    /// TDC: IBS written with K_P, K_D (Remark 2).
    Tdc(TdcSpec) = "tdc",
    /// AISMC (2.19)–(2.31).
    Aismc(AismcSpec) = "aismc",
    /// ASMC: TDC + adaptive SMC of reference [29] with the Ch. 2 values (ϕ = 2.5e3).
    Asmc(AsmcKind) = "asmc",
    /// TSMC: the same controller with the Ch. 3 values (ϕ = 2.5e4).
    Tsmc(TsmcKind) = "tsmc",
    /// ABS: adaptive backstepping of reference [72] on the nominal model.
    Abs(AbsSpec) = "abs",
    /// IMPC (3.2)–(3.10), Sec. 3.4.1 values; the limits are the scenario's `[limits]`.
    Impc(ImpcSpec) = "impc",
    /// HIMPC (4.28)–(4.34) on the reference's task hierarchy.
    Himpc(HimpcKind) = "himpc",
    /// HIQP: HIMPC with N = 1 (Sec. 4.5.2).
    Hiqp(HiqpKind) = "hiqp",
    /// OSF: operational-space control with null-space projections on the nominal model ([150] style).
    Osf(OsfKind) = "osf",
    /// TDEOSF: the same with M̄ and TDE ([145] style).
    Tdeosf(TdeosfKind) = "tdeosf",
    /// HQP: model-based hierarchical QPs with Cartesian-force costs ([61] style).
    Hqp(HqpKind) = "hqp",
    /// Computed torque on the nominal model (not in the dissertation).
    ComputedTorque(ComputedTorqueSpec) = "computed_torque",
}

/// `g_bar` from the scenario, or the dissertation's for its robots.
pub(crate) fn g_bar(spec: &Option<ScalarOrVec>, s: &Scenario, n: usize) -> ExperimentResult<Vec<f64>> {
    if let Some(g) = spec {
        return g.expand("controller.g_bar", n);
    }
    match (s.robot.as_str(), n) {
        ("planar3" | "planar3_vertical", 3) => Ok(vec![14.0, 32.0, 80.0]),
        ("iiwa14", 7) => {
            Ok([0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003].iter().map(|m| 1.0 / m).collect())
        }
        _ => Err(ExperimentError::Scenario {
            key: "controller.g_bar".into(),
            value: "(missing)".into(),
            reason: format!("no dissertation default for robot '{}': give ḡ = M̄⁻¹ per joint", s.robot),
        }),
    }
}

/// M̄ = ḡ⁻¹ for the TDE check.
pub(crate) fn inverse(g: Vec<f64>) -> Option<Vec<f64>> {
    Some(g.iter().map(|g| 1.0 / g).collect())
}

/// The scenario's value, or `default` sized for `n` joints ([`per_joint`]).
pub(crate) fn or_default(
    spec: &Option<ScalarOrVec>,
    key: &str,
    n: usize,
    default: &[f64],
) -> ExperimentResult<Vec<f64>> {
    match spec {
        Some(v) => v.expand(key, n),
        None => Ok(per_joint(default, n)),
    }
}

/// A dissertation default given per joint (for planar3's 3 joints, or one value for all) sized
/// for `n` joints: the first `n` values, extended by repeating the last one (docs/scenarios.md,
/// "Controller defaults on any robot").
pub(crate) fn per_joint(default: &[f64], n: usize) -> Vec<f64> {
    (0..n).map(|i| default[i.min(default.len() - 1)]).collect()
}

/// M̄ of Chapter 4: the scenario's, or the dissertation's for its robots (planar3: 0.033 per
/// joint, Sec. 4.5.1 — not the ḡ of Chapters 2–3; iiwa14: Sec. 4.6.1).
pub(crate) fn m_bar_ch4(spec: &Option<ScalarOrVec>, s: &Scenario, n: usize) -> ExperimentResult<Vec<f64>> {
    if let Some(m) = spec {
        return m.expand("controller.m_bar", n);
    }
    match (s.robot.as_str(), n) {
        ("planar3" | "planar3_vertical", 3) => Ok(vec![0.033; 3]),
        ("iiwa14", 7) => Ok(vec![0.1, 0.21, 0.033, 0.042, 0.001, 0.001, 0.0003]),
        _ => Err(ExperimentError::Scenario {
            key: "controller.m_bar".into(),
            value: "(missing)".into(),
            reason: format!("no dissertation default for robot '{}': give M̄ per joint", s.robot),
        }),
    }
}

/// The reference's tasks with K_P, K_V per task: from the scenario's `[[tasks]]` when it has them
/// (each task's `kp`, `kv`, its `weight` and the inequality tasks for a controller that `reads`
/// them),
/// else `controller.stiffness` / `controller.damping`; by default Tables 4.1 / 4.5: 200 / 10 for
/// the first task, 50 / 5 for the others.
pub(crate) fn task_hierarchy(
    model: &Model,
    template: &ReferenceSample,
    scenario: &Scenario,
    stiffness: &Option<ScalarOrVec>,
    damping: &Option<ScalarOrVec>,
    reads: TaskOptions,
) -> ExperimentResult<Tasks> {
    let tasks = task_gains_and_weights(model, template, scenario, stiffness, damping, reads)?;
    let bounds = crate::tasks::task_bounds(scenario, model)?;
    if bounds.is_empty() {
        return Ok(tasks);
    }
    if !reads.bounds {
        return Err(ExperimentError::Scenario {
            key: format!("tasks.{}", bounds[0].name),
            value: "(lower / upper)".into(),
            reason: format!(
                "{} takes no inequality tasks: himpc, hiqp and hqp do",
                scenario.controller.kind()
            ),
        });
    }
    Ok(tasks.with_bounds(&bounds)?)
}

/// What a task-space controller reads of `[[tasks]]` beyond the targets and gains.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaskOptions {
    /// Each task's `weight` (a cost per level).
    pub(crate) weight: bool,
    /// Inequality tasks.
    pub(crate) bounds: bool,
}

fn task_gains_and_weights(
    model: &Model,
    template: &ReferenceSample,
    scenario: &Scenario,
    stiffness: &Option<ScalarOrVec>,
    damping: &Option<ScalarOrVec>,
    reads: TaskOptions,
) -> ExperimentResult<Tasks> {
    let k = template.tasks.len();
    if k == 0 {
        return Err(ExperimentError::Scenario {
            key: "reference.kind".into(),
            value: "(joint reference)".into(),
            reason:
                "a task-space controller needs a task reference ([[tasks]], rt1 … rt4, cartesian_waypoints)"
                    .into(),
        });
    }
    let default = |i: usize, first: f64, rest: f64| if i == 0 { first } else { rest };
    // The file's gains of each of the reference's tasks, matched by name.
    let file: Option<Vec<crate::tasks::TaskGains>> = crate::tasks::file_gains(scenario)
        .and_then(|g| template.tasks.iter().map(|t| g.get(&t.name).copied()).collect());
    let Some(file) = file else {
        let kp = match stiffness {
            Some(v) => v.expand("controller.stiffness", k)?,
            None => (0..k).map(|i| default(i, 200.0, 50.0)).collect(),
        };
        let kd = match damping {
            Some(v) => v.expand("controller.damping", k)?,
            None => (0..k).map(|i| default(i, 10.0, 5.0)).collect(),
        };
        return Ok(Tasks::from_reference(model, template, &kp, &kd)?);
    };
    for (key, given) in
        [("controller.stiffness", stiffness.is_some()), ("controller.damping", damping.is_some())]
    {
        if given {
            return Err(ExperimentError::Scenario {
                key: key.into(),
                value: "(given)".into(),
                reason: "with [[tasks]] the gains are each task's `kp` and `kv`".into(),
            });
        }
    }
    let kp: Vec<f64> =
        file.iter().enumerate().map(|(i, g)| g.kp.unwrap_or(default(i, 200.0, 50.0))).collect();
    let kd: Vec<f64> = file.iter().enumerate().map(|(i, g)| g.kv.unwrap_or(default(i, 10.0, 5.0))).collect();
    let tasks = Tasks::from_reference(model, template, &kp, &kd)?;
    if !file.iter().any(|g| g.weight.is_some()) {
        return Ok(tasks);
    }
    if !reads.weight {
        return Err(ExperimentError::Scenario {
            key: "tasks.weight".into(),
            value: format!("{:?}", file.iter().map(|g| g.weight).collect::<Vec<_>>()),
            reason: format!(
                "{} has no cost per level to weight: only himpc and hiqp read it",
                scenario.controller.kind()
            ),
        });
    }
    let w: Vec<f64> = file.iter().map(|g| g.weight.unwrap_or(1.0)).collect();
    Ok(tasks.with_weights(&w)?)
}

/// The model a model-based controller is given: the nominal one (default, every inertia scaled
/// by 0.85), the plant's (`"exact"`), or one drawn with per-link errors from `seed`
/// (`"perturbed"`, [`perturbed_model`]).
pub(crate) fn baseline_model(which: &Option<String>, model: &Model, seed: u64) -> ExperimentResult<Model> {
    match which.as_deref() {
        None | Some("nominal") => Ok(nominal_model(model)?),
        Some("exact") => Ok(model.clone()),
        Some("perturbed") => perturbed_model(model, seed),
        Some(other) => Err(ExperimentError::Scenario {
            key: "controller.model".into(),
            value: format!("\"{other}\""),
            reason: "expected \"nominal\", \"perturbed\" or \"exact\"".into(),
        }),
    }
}

/// Relative mass error of [`perturbed_model`] (±).
pub const PERTURBED_MASS: f64 = 0.2;
/// Centre-of-mass error per axis, m (±).
pub const PERTURBED_COM: f64 = 0.02;
/// Relative error of each principal moment of inertia (±).
pub const PERTURBED_INERTIA: f64 = 0.2;

/// A nominal model with the parameter errors of an identification: for every link with mass,
/// its mass × (1 + u), |u| ≤ 20 %; its centre of mass moved by up to ±2 cm per axis; each
/// principal moment about the centre of mass × (1 + u), |u| ≤ 20 %, the principal axes kept and
/// the moments redrawn until they satisfy the triangle inequality (a physical inertia). The u
/// are uniform, drawn from `seed` (ChaCha8). Armature and friction are the URDF's.
pub fn perturbed_model(model: &Model, seed: u64) -> ExperimentResult<Model> {
    use rand::{Rng, SeedableRng};
    use tdectl_model::spatial::{Inertia, Mat3, Vec3};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x4d6f_6465_6c45_7272);
    let mut u = move || rng.gen_range(-1.0..=1.0);
    let mut m = model.clone();
    for b in 0..model.joints().len() {
        let i = *model.body_inertia(b);
        if i.mass <= 0.0 {
            continue;
        }
        let c = i.com();
        let sc = tdectl_model::spatial::skew(&c);
        let i_c: Mat3 = i.rotational + sc * sc * i.mass;
        let eig = nalgebra::SymmetricEigen::new(i_c);
        let mass = i.mass * (1.0 + PERTURBED_MASS * u());
        let com = c + Vec3::new(u(), u(), u()) * PERTURBED_COM;
        let mut moments = eig.eigenvalues;
        for _ in 0..1000 {
            let d = eig.eigenvalues.map(|l| l * (1.0 + PERTURBED_INERTIA * u()));
            if d.iter().all(|&x| x >= 0.0)
                && d[0] <= d[1] + d[2]
                && d[1] <= d[0] + d[2]
                && d[2] <= d[0] + d[1]
            {
                moments = d;
                break;
            }
        }
        let rotated = eig.eigenvectors * Mat3::from_diagonal(&moments) * eig.eigenvectors.transpose();
        m.set_body_inertia(b, Inertia::from_com(mass, com, rotated))?;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::ControllerSpec;

    #[test]
    fn every_registered_kind_parses_and_is_documented() {
        let docs = include_str!("../../../../docs/scenarios.md");
        for kind in ControllerSpec::KINDS {
            let extra = if *kind == "pd" { "\nkp = 1.0\nkd = 1.0" } else { "" };
            let text = format!("kind = \"{kind}\"{extra}");
            let spec: ControllerSpec = toml::from_str(&text).unwrap_or_else(|e| panic!("{kind}: {e}"));
            assert_eq!(spec.kind(), *kind);
            // The controllers' table of docs/scenarios.md names each kind in its first column.
            let documented = docs.lines().any(|l| {
                l.starts_with("| `") && l.split('|').nth(1).is_some_and(|c| c.contains(&format!("`{kind}`")))
            });
            assert!(documented, "controller kind `{kind}` is not in docs/scenarios.md's table");
        }
        let err = toml::from_str::<ControllerSpec>("kind = \"lqr_magic\"").unwrap_err().to_string();
        assert!(err.contains("unknown variant `lqr_magic`"), "{err}");
        let err = toml::from_str::<ControllerSpec>("kind = \"ibs\"\nki = 1.0").unwrap_err().to_string();
        assert!(err.contains("unknown field `ki`"), "{err}");
    }
}
