//! The task-space baselines of Chapter 4: OSF, TDEOSF and HQP. Omitted parameters take their
//! defaults; the torque limits are the scenario's `[limits]`.

use super::{baseline_model, task_hierarchy, BuildContext, ControllerSection, TdeInertiaKeys};
use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::ScalarOrVec;
use serde::{Deserialize, Serialize};
use tdectl_control::hqp::{Hqp, HqpConfig};
use tdectl_control::osf::{Osf, OsfConfig};
use tdectl_control::task::Tasks;
use tdectl_control::tdeosf::{Tdeosf, TdeosfConfig};
use tdectl_control::Controller;

/// Parameters of the task-space baselines OSF, TDEOSF, HQP (omitted: their defaults).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskBaselineSpec {
    /// K_P per task (Tables 4.1 / 4.5: 200 for the first task, 50 for the others).
    #[serde(default)]
    pub stiffness: Option<ScalarOrVec>,
    /// K_V per task (10, then 5).
    #[serde(default)]
    pub damping: Option<ScalarOrVec>,
    /// TDEOSF's M̄ (the dissertation's, as for HIMPC).
    #[serde(default)]
    pub m_bar: Option<ScalarOrVec>,
    /// Relative eigenvalue floor below which an inverted matrix counts as singular (1e-4).
    #[serde(default)]
    pub singular_tolerance: Option<f64>,
    /// OSF/TDEOSF joint damping in the remaining null space, 1/s (10).
    #[serde(default)]
    pub null_damping: Option<f64>,
    /// HQP's ε (1e-6).
    #[serde(default)]
    pub regularization: Option<f64>,
    /// `"nominal"` (the identified model of docs/ARCHITECTURE.md, default) or `"exact"`: the
    /// model of OSF and HQP, and of TDEOSF with `tde_inertia = "model"`.
    #[serde(default)]
    pub model: Option<String>,
    /// `"constant"` (M̄, the dissertation's; default) or `"model"`: TDEOSF with M̂(q) of `model`
    /// in place of M̄ each step (a labelled diagnostic). OSF and HQP refuse it.
    #[serde(default)]
    pub tde_inertia: Option<String>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: M̂(q) × this (1; ours, docs/beyond.md).
    #[serde(default)]
    pub model_scale: Option<f64>,
    /// With `tde_inertia = "model"`/`"model_diagonal"`: rotor inertia added to M̂(q)'s diagonal
    /// after the scale, kg·m² per joint (none; ours, docs/beyond.md).
    #[serde(default)]
    pub model_armature: Option<ScalarOrVec>,
}

impl TaskBaselineSpec {
    /// OSF and HQP are model-based: they have no TDE inertia to replace.
    fn no_tde_inertia(&self, kind: &str) -> ExperimentResult<()> {
        match &self.tde_inertia {
            None => Ok(()),
            Some(v) => Err(ExperimentError::Scenario {
                key: "controller.tde_inertia".into(),
                value: format!("\"{v}\""),
                reason: format!(
                    "{kind} uses its model's inertia, not time-delay estimation; choose it with `model`"
                ),
            }),
        }
    }

    fn tasks(&self, c: &BuildContext, bounds: bool) -> ExperimentResult<Tasks> {
        let reads = super::TaskOptions { weight: false, bounds };
        task_hierarchy(c.model, c.template, c.scenario, &self.stiffness, &self.damping, reads)
    }

    fn gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        (self.stiffness.clone(), self.damping.clone())
    }
}

/// `kind = "osf"`.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct OsfKind(pub TaskBaselineSpec);

impl ControllerSection for OsfKind {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let spec = &self.0;
        spec.no_tde_inertia("osf")?;
        let d = OsfConfig::new(spec.tasks(c, false)?, c.torque_limit());
        let cfg = OsfConfig {
            singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
            null_damping: spec.null_damping.unwrap_or(d.null_damping),
            ..d
        };
        Ok(Box::new(Osf::new(baseline_model(&spec.model, c.model, c.scenario.seed)?, cfg)?))
    }

    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        self.0.gains()
    }
}

/// `kind = "tdeosf"`.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct TdeosfKind(pub TaskBaselineSpec);

impl ControllerSection for TdeosfKind {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let spec = &self.0;
        let tasks = spec.tasks(c, false)?;
        let d = TdeosfConfig::new(tasks, c.m_bar_ch4(&spec.m_bar)?, c.torque_limit());
        let cfg = TdeosfConfig {
            singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
            null_damping: spec.null_damping.unwrap_or(d.null_damping),
            ..d
        };
        c.tde_boxed(Tdeosf::new(cfg)?)
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        Ok(Some(c.m_bar_ch4(&self.0.m_bar)?))
    }

    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        self.0.gains()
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

/// `kind = "hqp"`.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct HqpKind(pub TaskBaselineSpec);

impl ControllerSection for HqpKind {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let spec = &self.0;
        spec.no_tde_inertia("hqp")?;
        let d = HqpConfig::new(spec.tasks(c, true)?, c.torque_limit());
        let cfg = HqpConfig {
            sample_time: c.scenario.sample_time,
            singular_tolerance: spec.singular_tolerance.unwrap_or(d.singular_tolerance),
            regularization: spec.regularization.unwrap_or(d.regularization),
            ..d
        };
        Ok(Box::new(Hqp::new(baseline_model(&spec.model, c.model, c.scenario.seed)?, cfg)?))
    }

    fn task_gains(&self) -> (Option<ScalarOrVec>, Option<ScalarOrVec>) {
        self.0.gains()
    }
}
