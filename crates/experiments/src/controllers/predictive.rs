//! The predictive controllers: IMPC (Ch. 3) and HIMPC/HIQP (Ch. 4). Omitted parameters take the
//! dissertation's values; the state and torque limits are the scenario's `[limits]`.

use super::{inverse, or_default, task_hierarchy, BuildContext, ControllerSection, TdeInertiaKeys};
use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::ScalarOrVec;
use serde::{Deserialize, Serialize};
use tdectl_control::himpc::{Himpc, HimpcConfig, JointDamping};
use tdectl_control::impc::{Budget, Impc, ImpcConfig, SoftConstraints};
use tdectl_control::margin::TdeMarginConfig;
use tdectl_control::Controller;

/// `kind = "impc"`: IMPC (3.2)–(3.10), Sec. 3.4.1 values.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ImpcSpec {
    /// ḡ = M̄⁻¹.
    #[serde(default)]
    pub g_bar: Option<ScalarOrVec>,
    /// Prediction horizon N (15).
    #[serde(default)]
    pub horizon: Option<usize>,
    /// Q diagonal: 4 block weights for (q, q̇, q(k−1), q̇(k−1)) ([500, 10, 50, 1]) or 4n
    /// entries in that order.
    #[serde(default)]
    pub state_weight: Option<Vec<f64>>,
    /// R diagonal (5).
    #[serde(default)]
    pub input_weight: Option<ScalarOrVec>,
    /// Exact-penalty weight ρ of the softened state constraints (1e6).
    #[serde(default)]
    pub soft_penalty: Option<f64>,
    /// Quadratic slack weight w (1e6).
    #[serde(default)]
    pub soft_weight: Option<f64>,
    /// QP iteration cap per step (500).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// One QP per joint (true, exact for diagonal ḡ, Q, R) or one dense QP for all (false).
    #[serde(default)]
    pub split_joints: Option<bool>,
    /// Not in the dissertation (ours, docs/beyond.md): the last predicted state weighted by P of
    /// the DARE of (3.5) with the same Q and R (false).
    #[serde(default)]
    pub terminal_cost: Option<bool>,
    /// Most QP iterations per step, all joints' QPs together (none; not the dissertation's):
    /// a joint whose QP would need more applies its last plan shifted by one step.
    #[serde(default)]
    pub budget_iterations: Option<usize>,
    /// Most wall time per step in the QPs, µs (none; opt-in: the run is no longer repeatable).
    #[serde(default)]
    pub budget_time_us: Option<f64>,
    /// Not in the dissertation (ours, docs/beyond.md): the state limits tightened by `factor` ×
    /// the largest TDE error measured over `tde_margin_window` periods (off).
    #[serde(default)]
    pub tde_margin: Option<f64>,
    /// Periods of that largest error (100).
    #[serde(default)]
    pub tde_margin_window: Option<usize>,
    /// `"constant"` (M̄, the dissertation's; default) or `"model"`: M̂(q) of `model` in place
    /// of M̄ each step (a labelled diagnostic, not the dissertation's method).
    #[serde(default)]
    pub tde_inertia: Option<String>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: M̂(q) × this (1; ours, docs/beyond.md).
    #[serde(default)]
    pub model_scale: Option<f64>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: rotor inertia added to M̂(q)'s diagonal
    /// after the scale, kg·m² per joint (none; ours, docs/beyond.md).
    #[serde(default)]
    pub model_armature: Option<ScalarOrVec>,
    /// With `tde_inertia = "model"`: `"nominal"` (the identified model, default) or `"exact"`
    /// (the plant's).
    #[serde(default)]
    pub model: Option<String>,
}

impl ImpcSpec {
    /// Q's diagonal: 4 block weights expanded per joint, or all 4n entries.
    pub(crate) fn state_weight(&self, n: usize) -> ExperimentResult<Vec<f64>> {
        match &self.state_weight {
            None => Ok(ImpcConfig::block_weights(&[500.0, 10.0, 50.0, 1.0], n)),
            Some(w) if w.len() == 4 => Ok(ImpcConfig::block_weights(&[w[0], w[1], w[2], w[3]], n)),
            Some(w) if w.len() == 4 * n => Ok(w.clone()),
            Some(w) => Err(ExperimentError::Scenario {
                key: "controller.state_weight".into(),
                value: format!("{w:?}"),
                reason: format!("needs 4 block weights or {} entries (4 per joint)", 4 * n),
            }),
        }
    }
}

impl ControllerSection for ImpcSpec {
    fn extensions(&self) -> Vec<String> {
        let mut v = margin_label(self.tde_margin);
        if self.terminal_cost == Some(true) {
            v.push(format!("{EXT}terminal_cost = true: the last predicted state weighted by P of the DARE of (3.5), {OURS}"));
        }
        v
    }

    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let (s, n) = (c.scenario, c.nv());
        let d =
            ImpcConfig::dissertation(s.sample_time, c.torque_limit(), c.limits.0.clone(), c.limits.1.clone());
        let state_weight = self.state_weight(n)?;
        let qp = tdectl_qp::Settings { max_iterations: self.max_iterations.unwrap_or(500), ..d.qp };
        let g = c.g_bar(&self.g_bar)?;
        let impc = Impc::new(ImpcConfig {
            g_bar: g.clone(),
            horizon: self.horizon.unwrap_or(d.horizon),
            state_weight,
            input_weight: or_default(&self.input_weight, "controller.input_weight", n, &[5.0])?,
            soft: SoftConstraints {
                penalty: self.soft_penalty.unwrap_or(d.soft.penalty),
                weight: self.soft_weight.unwrap_or(d.soft.weight),
            },
            qp,
            split_joints: self.split_joints.unwrap_or(d.split_joints),
            terminal_cost: self.terminal_cost.unwrap_or(false),
            torque_rate: c.native_torque_rate()?,
            budget: Budget { iterations: self.budget_iterations, time_us: self.budget_time_us },
            tde_margin: tde_margin(self.tde_margin, self.tde_margin_window)?,
            ..d
        })?;
        c.tde_wrapped(Box::new(impc), g)
    }

    fn takes_torque_rate(&self) -> bool {
        true
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        Ok(inverse(c.g_bar(&self.g_bar)?))
    }

    fn tde_inertia_keys(&self) -> Option<TdeInertiaKeys<'_>> {
        Some(TdeInertiaKeys {
            tde_inertia: &self.tde_inertia,
            model: &self.model,
            model_scale: &self.model_scale,
            model_armature: &self.model_armature,
        })
    }
}

/// Parameters of HIMPC/HIQP (omitted: Sec. 4.5.1 / 4.6.1 values).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HimpcSpec {
    /// M̄ diagonal (planar3: 0.033 per joint, Sec. 4.5.1; iiwa14: Sec. 4.6.1's).
    #[serde(default)]
    pub m_bar: Option<ScalarOrVec>,
    /// Prediction horizon N (5; `hiqp`: 1).
    #[serde(default)]
    pub horizon: Option<usize>,
    /// Qᵢ weight per level, or one for all (200).
    #[serde(default)]
    pub task_weight: Option<ScalarOrVec>,
    /// Rᵢ weight per level, or one for all (10).
    #[serde(default)]
    pub input_weight: Option<ScalarOrVec>,
    /// K_P per task in the reference's task order, or one for all (Tables 4.1/4.5: 200 for the
    /// first task, 50 for the others).
    #[serde(default)]
    pub stiffness: Option<ScalarOrVec>,
    /// K_V per task (10 for the first, 5 for the others).
    #[serde(default)]
    pub damping: Option<ScalarOrVec>,
    /// Exact-penalty weight ρ of softened state limits (1e6).
    #[serde(default)]
    pub soft_penalty: Option<f64>,
    /// Quadratic slack weight w (1e6).
    #[serde(default)]
    pub soft_weight: Option<f64>,
    /// QP iteration cap per level (500).
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Not in the dissertation: K_V of an extra lowest level damping every joint (off).
    #[serde(default)]
    pub null_damping: Option<f64>,
    /// Not in the dissertation (ours, docs/beyond.md): ρ of a joint damping term
    /// ρ Σ‖q̈ + K_V q̇‖² in every level's cost (off).
    #[serde(default)]
    pub joint_damping: Option<f64>,
    /// K_V of that term, 1/s (10).
    #[serde(default)]
    pub joint_damping_kv: Option<f64>,
    /// The first level (1-based) whose cost carries that term (1: every level).
    #[serde(default)]
    pub joint_damping_from: Option<usize>,
    /// Most QP iterations per step over all levels (none; not the dissertation's): a level that
    /// would need more is dropped with those below it, the last finished level's solution applied.
    #[serde(default)]
    pub budget_iterations: Option<usize>,
    /// Most wall time per step in the QPs, µs (none; opt-in: the run is no longer repeatable).
    #[serde(default)]
    pub budget_time_us: Option<f64>,
    /// Not in the dissertation (ours, docs/beyond.md): the state limits tightened by `factor` ×
    /// the largest TDE error measured over `tde_margin_window` periods (off).
    #[serde(default)]
    pub tde_margin: Option<f64>,
    /// Periods of that largest error (100).
    #[serde(default)]
    pub tde_margin_window: Option<usize>,
    /// `"constant"` (M̄, the dissertation's; default) or `"model"`: M̂(q) of `model` in place
    /// of M̄ each step (a labelled diagnostic, not the dissertation's method).
    #[serde(default)]
    pub tde_inertia: Option<String>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: M̂(q) × this (1; ours, docs/beyond.md).
    #[serde(default)]
    pub model_scale: Option<f64>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: rotor inertia added to M̂(q)'s diagonal
    /// after the scale, kg·m² per joint (none; ours, docs/beyond.md).
    #[serde(default)]
    pub model_armature: Option<ScalarOrVec>,
    /// With `tde_inertia = "model"`: `"nominal"` (the identified model, default) or `"exact"`
    /// (the plant's).
    #[serde(default)]
    pub model: Option<String>,
}

impl HimpcSpec {
    /// HIMPC, or HIQP (N = 1) when `hiqp`.
    fn build_as(&self, c: &BuildContext, hiqp: bool) -> ExperimentResult<Box<dyn Controller>> {
        let s = c.scenario;
        let tasks = task_hierarchy(
            c.model,
            c.template,
            c.scenario,
            &self.stiffness,
            &self.damping,
            super::TaskOptions { weight: true, bounds: true },
        )?;
        let r = tasks.levels();
        let m_bar = c.m_bar_ch4(&self.m_bar)?;
        let (pos, vel) = (c.limits.0.clone(), c.limits.1.clone());
        let mut d = HimpcConfig::dissertation(tasks, m_bar, s.sample_time, c.torque_limit(), pos, vel);
        if hiqp {
            d = d.hiqp();
        }
        let per_level = |v: &Option<ScalarOrVec>, key: &str, default: f64| match v {
            Some(v) => v.expand(key, r),
            None => Ok(vec![default; r]),
        };
        let cfg = HimpcConfig {
            horizon: self.horizon.unwrap_or(d.horizon),
            task_weight: per_level(&self.task_weight, "controller.task_weight", 200.0)?,
            input_weight: per_level(&self.input_weight, "controller.input_weight", 10.0)?,
            soft: SoftConstraints {
                penalty: self.soft_penalty.unwrap_or(d.soft.penalty),
                weight: self.soft_weight.unwrap_or(d.soft.weight),
            },
            qp: tdectl_qp::Settings { max_iterations: self.max_iterations.unwrap_or(500), ..d.qp },
            null_damping: self.null_damping,
            joint_damping: joint_damping(
                self.joint_damping,
                self.joint_damping_kv,
                self.joint_damping_from,
                r,
            )?,
            torque_rate: c.native_torque_rate()?,
            budget: Budget { iterations: self.budget_iterations, time_us: self.budget_time_us },
            tde_margin: tde_margin(self.tde_margin, self.tde_margin_window)?,
            ..d
        };
        let g = cfg.m_bar.iter().map(|m| 1.0 / m).collect();
        c.tde_wrapped(Box::new(Himpc::new(cfg)?), g)
    }

    fn m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        Ok(Some(c.m_bar_ch4(&self.m_bar)?))
    }
}

/// `kind = "himpc"`: HIMPC (4.28)–(4.34) on the reference's task hierarchy.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct HimpcKind(pub HimpcSpec);

impl ControllerSection for HimpcKind {
    fn extensions(&self) -> Vec<String> {
        self.0.extensions()
    }

    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        self.0.build_as(c, false)
    }

    fn takes_torque_rate(&self) -> bool {
        true
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        self.0.m_bar(c)
    }

    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        (self.0.stiffness.clone(), self.0.damping.clone())
    }

    fn tde_inertia_keys(&self) -> Option<TdeInertiaKeys<'_>> {
        Some(TdeInertiaKeys {
            tde_inertia: &self.0.tde_inertia,
            model: &self.0.model,
            model_scale: &self.0.model_scale,
            model_armature: &self.0.model_armature,
        })
    }
}

/// `kind = "hiqp"`: HIMPC with N = 1 (Sec. 4.5.2).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct HiqpKind(pub HimpcSpec);

impl ControllerSection for HiqpKind {
    fn extensions(&self) -> Vec<String> {
        self.0.extensions()
    }

    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        self.0.build_as(c, true)
    }

    fn takes_torque_rate(&self) -> bool {
        true
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        self.0.m_bar(c)
    }

    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        (self.0.stiffness.clone(), self.0.damping.clone())
    }

    fn tde_inertia_keys(&self) -> Option<TdeInertiaKeys<'_>> {
        Some(TdeInertiaKeys {
            tde_inertia: &self.0.tde_inertia,
            model: &self.0.model,
            model_scale: &self.0.model_scale,
            model_armature: &self.0.model_armature,
        })
    }
}

/// How every extension's label starts and ends.
const EXT: &str = "controller.";
const OURS: &str = "an extension (ours, docs/beyond.md), not the dissertation's method";

/// The label of `tde_margin`, if on.
fn margin_label(factor: Option<f64>) -> Vec<String> {
    factor
        .map(|f| format!("{EXT}tde_margin = {f}: state limits tightened by the measured TDE error, {OURS}"))
        .into_iter()
        .collect()
}

impl HimpcSpec {
    /// The labels of the joint damping and the TDE margin, if on.
    fn extensions(&self) -> Vec<String> {
        let mut v = margin_label(self.tde_margin);
        if let Some(rho) = self.joint_damping {
            let from = self.joint_damping_from.unwrap_or(1);
            v.push(format!(
                "{EXT}joint_damping = {rho}: ρ‖q̈ + K_V q̇‖² of the predicted joint motion in the cost of every level from level {from} on, {OURS}"
            ));
        }
        v
    }
}

/// `tde_margin` and `tde_margin_window` (ours): the margin's settings, or none.
fn tde_margin(factor: Option<f64>, window: Option<usize>) -> ExperimentResult<Option<TdeMarginConfig>> {
    match (factor, window) {
        (Some(factor), w) => Ok(Some(TdeMarginConfig { factor, window: w.unwrap_or(100) })),
        (None, Some(w)) => Err(ExperimentError::Scenario {
            key: "controller.tde_margin_window".into(),
            value: format!("{w}"),
            reason: "needs controller.tde_margin (its factor)".into(),
        }),
        (None, None) => Ok(None),
    }
}

/// `controller.joint_damping`, `joint_damping_kv` and `joint_damping_from` for a hierarchy of
/// `levels`: the term or none; the latter two need the first.
fn joint_damping(
    weight: Option<f64>,
    kv: Option<f64>,
    from: Option<usize>,
    levels: usize,
) -> ExperimentResult<Option<JointDamping>> {
    let needs = |key: &str, value: String| ExperimentError::Scenario {
        key: format!("controller.{key}"),
        value,
        reason: "needs controller.joint_damping (its weight ρ)".into(),
    };
    let Some(weight) = weight else {
        return match (kv, from) {
            (Some(kv), _) => Err(needs("joint_damping_kv", format!("{kv}"))),
            (None, Some(from)) => Err(needs("joint_damping_from", format!("{from}"))),
            (None, None) => Ok(None),
        };
    };
    let first_level = match from {
        None => 0,
        Some(0) => {
            return Err(ExperimentError::Scenario {
                key: "controller.joint_damping_from".into(),
                value: "0".into(),
                reason: "levels count from 1".into(),
            })
        }
        Some(l) if l > levels => {
            return Err(ExperimentError::Scenario {
                key: "controller.joint_damping_from".into(),
                value: format!("{l}"),
                reason: format!("must be a level of the hierarchy, 1 … {levels}"),
            })
        }
        Some(l) => l - 1,
    };
    Ok(Some(JointDamping { weight, kv: kv.unwrap_or(10.0), first_level }))
}
