//! Joint-space controllers: PD, computed torque, IBS/TDC (Ch. 2–3), AISMC (Ch. 2), ASMC/TSMC,
//! ABS. Omitted parameters take the dissertation's values.

use super::{baseline_model, inverse, or_default, BuildContext, ControllerSection, TdeInertiaKeys};
use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::ScalarOrVec;
use serde::{Deserialize, Serialize};
use tdectl_control::abs::{nominal_model, Abs, AbsConfig};
use tdectl_control::aismc::{Aismc, AismcConfig, Barrier};
use tdectl_control::asmc::{Asmc, AsmcConfig};
use tdectl_control::computed_torque::{ComputedTorque, ComputedTorqueConfig};
use tdectl_control::ibs::{Ibs, IbsConfig, TdcConfig};
use tdectl_control::pd::{Pd, PdConfig};
use tdectl_control::Controller;

/// `kind = "pd"`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PdSpec {
    /// K_P per joint (or one for all), N·m/rad.
    pub kp: ScalarOrVec,
    /// K_D per joint (or one for all), N·m·s/rad.
    pub kd: ScalarOrVec,
}

impl ControllerSection for PdSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let n = c.nv();
        let cfg = PdConfig {
            kp: self.kp.expand("controller.kp", n)?,
            kd: self.kd.expand("controller.kd", n)?,
            torque_limit: c.torque_limit(),
        };
        Ok(Box::new(Pd::new(cfg, n)?))
    }
}

/// `kind = "ibs"`: IBS (2.1)–(2.3).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IbsSpec {
    /// ḡ = M̄⁻¹.
    #[serde(default)]
    pub g_bar: Option<ScalarOrVec>,
    /// k₁ (8).
    #[serde(default)]
    pub k1: Option<ScalarOrVec>,
    /// k₂ (8).
    #[serde(default)]
    pub k2: Option<ScalarOrVec>,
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

impl ControllerSection for IbsSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let n = c.nv();
        c.tde_boxed(Ibs::new(IbsConfig {
            g_bar: c.g_bar(&self.g_bar)?,
            k1: or_default(&self.k1, "controller.k1", n, &[8.0])?,
            k2: or_default(&self.k2, "controller.k2", n, &[8.0])?,
            torque_limit: c.torque_limit(),
        })?)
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

/// `kind = "tdc"`: IBS written with K_P, K_D (Remark 2).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TdcSpec {
    /// ḡ = M̄⁻¹.
    #[serde(default)]
    pub g_bar: Option<ScalarOrVec>,
    /// K_P (64).
    #[serde(default)]
    pub kp: Option<ScalarOrVec>,
    /// K_D (16).
    #[serde(default)]
    pub kd: Option<ScalarOrVec>,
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

impl ControllerSection for TdcSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let n = c.nv();
        c.tde_boxed(Ibs::tdc(TdcConfig {
            g_bar: c.g_bar(&self.g_bar)?,
            kp: or_default(&self.kp, "controller.kp", n, &[64.0])?,
            kd: or_default(&self.kd, "controller.kd", n, &[16.0])?,
            torque_limit: c.torque_limit(),
        })?)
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

/// `kind = "aismc"`: AISMC (2.19)–(2.31).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AismcSpec {
    /// ḡ = M̄⁻¹.
    #[serde(default)]
    pub g_bar: Option<ScalarOrVec>,
    /// k₁ (8).
    #[serde(default)]
    pub k1: Option<ScalarOrVec>,
    /// k₂ (8).
    #[serde(default)]
    pub k2: Option<ScalarOrVec>,
    /// Q = q_weight·I (20).
    #[serde(default)]
    pub q_weight: Option<f64>,
    /// R = r_weight·I (1).
    #[serde(default)]
    pub r_weight: Option<f64>,
    /// With the LQR term (true).
    #[serde(default)]
    pub lqr: Option<bool>,
    /// b (10/11).
    #[serde(default)]
    pub b: Option<f64>,
    /// Setting bounds ϖ ([0.002, 0.001, 0.001]).
    #[serde(default)]
    pub setting_bound: Option<ScalarOrVec>,
    /// ϕ (50).
    #[serde(default)]
    pub phi: Option<f64>,
    /// ς (1e-5).
    #[serde(default)]
    pub varsigma: Option<f64>,
    /// ι (1e-5).
    #[serde(default)]
    pub iota: Option<f64>,
    /// r(0) (0).
    #[serde(default)]
    pub r0: Option<f64>,
    /// `"proposed"` (2.27)–(2.30) or `"psdbf88"` (reference [88]'s barrier as the gain).
    #[serde(default)]
    pub barrier: Option<String>,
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

impl ControllerSection for AismcSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let (s, n) = (c.scenario, c.nv());
        let d = AismcConfig::dissertation(s.sample_time, c.torque_limit());
        let barrier = match self.barrier.as_deref() {
            None | Some("proposed") => Barrier::Proposed,
            Some("psdbf88") => Barrier::Obeng,
            Some(other) => {
                return Err(ExperimentError::Scenario {
                    key: "controller.barrier".into(),
                    value: format!("\"{other}\""),
                    reason: "expected \"proposed\" or \"psdbf88\"".into(),
                })
            }
        };
        let setting_bound = or_default(&self.setting_bound, "controller.setting_bound", n, &d.setting_bound)?;
        c.tde_boxed(Aismc::new(AismcConfig {
            g_bar: c.g_bar(&self.g_bar)?,
            k1: or_default(&self.k1, "controller.k1", n, &[8.0])?,
            k2: or_default(&self.k2, "controller.k2", n, &[8.0])?,
            q_weight: self.q_weight.unwrap_or(d.q_weight),
            r_weight: self.r_weight.unwrap_or(d.r_weight),
            lqr: self.lqr.unwrap_or(true),
            b: self.b.unwrap_or(d.b),
            setting_bound,
            phi: self.phi.unwrap_or(d.phi),
            varsigma: self.varsigma.unwrap_or(d.varsigma),
            iota: self.iota.unwrap_or(d.iota),
            r0: self.r0.unwrap_or(d.r0),
            barrier,
            sample_time: s.sample_time,
            torque_limit: c.torque_limit(),
        })?)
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

/// Parameters of ASMC/TSMC (omitted: the chapter's values).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AsmcSpec {
    /// ḡ = M̄⁻¹.
    #[serde(default)]
    pub g_bar: Option<ScalarOrVec>,
    /// K_P (64).
    #[serde(default)]
    pub kp: Option<ScalarOrVec>,
    /// K_D (16).
    #[serde(default)]
    pub kd: Option<ScalarOrVec>,
    /// α (50).
    #[serde(default)]
    pub alpha: Option<ScalarOrVec>,
    /// ϕ (2.5e3 for ASMC, 2.5e4 for TSMC).
    #[serde(default)]
    pub phi: Option<ScalarOrVec>,
    /// ε ([0.002, 0.001, 0.001]).
    #[serde(default)]
    pub setting_bound: Option<ScalarOrVec>,
    /// ι of the gain's decrease −(ϕ/α)/max(|s|, ι) inside the bound, rad/s (1e-5).
    #[serde(default)]
    pub iota: Option<f64>,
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

impl AsmcSpec {
    fn build_with(&self, d: AsmcConfig, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let (s, n) = (c.scenario, c.nv());
        c.tde_boxed(Asmc::new(AsmcConfig {
            g_bar: c.g_bar(&self.g_bar)?,
            kp: or_default(&self.kp, "controller.kp", n, &d.kp)?,
            kd: or_default(&self.kd, "controller.kd", n, &d.kd)?,
            alpha: or_default(&self.alpha, "controller.alpha", n, &d.alpha)?,
            phi: or_default(&self.phi, "controller.phi", n, &d.phi)?,
            setting_bound: or_default(&self.setting_bound, "controller.setting_bound", n, &d.setting_bound)?,
            k0: vec![d.k_min; n],
            iota: self.iota.unwrap_or(d.iota),
            sample_time: s.sample_time,
            ..d
        })?)
    }

    fn m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        Ok(inverse(c.g_bar(&self.g_bar)?))
    }
}

/// `kind = "asmc"`: the Chapter 2 values.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct AsmcKind(pub AsmcSpec);

impl ControllerSection for AsmcKind {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        self.0.build_with(AsmcConfig::chapter2(c.torque_limit()), c)
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        self.0.m_bar(c)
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

/// `kind = "tsmc"`: the Chapter 3 values.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(transparent)]
pub struct TsmcKind(pub AsmcSpec);

impl ControllerSection for TsmcKind {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        self.0.build_with(AsmcConfig::chapter3(c.torque_limit()), c)
    }

    fn tde_m_bar(&self, c: &BuildContext) -> ExperimentResult<Option<Vec<f64>>> {
        self.0.m_bar(c)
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

/// `kind = "abs"`: adaptive backstepping of reference [72] on the nominal model.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AbsSpec {
    /// k₁ (8).
    #[serde(default)]
    pub k1: Option<ScalarOrVec>,
    /// k₂ (8).
    #[serde(default)]
    pub k2: Option<ScalarOrVec>,
    /// Adaptation gain Γ diagonal, one value or 3n (0.5).
    #[serde(default)]
    pub gamma: Option<ScalarOrVec>,
}

impl ControllerSection for AbsSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let n = c.nv();
        let d = AbsConfig::dissertation(c.torque_limit());
        let gamma = match &self.gamma {
            Some(ScalarOrVec::Scalar(g)) => vec![*g; 3 * n],
            Some(ScalarOrVec::Vec(v)) if v.len() == 3 * n => v.clone(),
            Some(ScalarOrVec::Vec(v)) => {
                return Err(ExperimentError::Scenario {
                    key: "controller.gamma".into(),
                    value: format!("{v:?}"),
                    reason: format!("needs {} entries (3 per joint) or a single number", 3 * n),
                })
            }
            None => d.gamma.clone(),
        };
        let cfg = AbsConfig {
            k1: or_default(&self.k1, "controller.k1", n, &[8.0])?,
            k2: or_default(&self.k2, "controller.k2", n, &[8.0])?,
            gamma,
            sample_time: c.scenario.sample_time,
            ..d
        };
        Ok(Box::new(Abs::new(nominal_model(c.model)?, cfg)?))
    }
}

/// `kind = "computed_torque"`: computed torque on the nominal model (not in the dissertation).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ComputedTorqueSpec {
    /// K_P (64).
    #[serde(default)]
    pub kp: Option<ScalarOrVec>,
    /// K_D (16).
    #[serde(default)]
    pub kd: Option<ScalarOrVec>,
    /// `"nominal"` (the identified model of docs/ARCHITECTURE.md, default) or `"exact"` (the
    /// plant's model).
    #[serde(default)]
    pub model: Option<String>,
}

impl ControllerSection for ComputedTorqueSpec {
    fn build_law(&self, c: &BuildContext) -> ExperimentResult<Box<dyn Controller>> {
        let n = c.nv();
        let cfg = ComputedTorqueConfig {
            kp: or_default(&self.kp, "controller.kp", n, &[64.0])?,
            kd: or_default(&self.kd, "controller.kd", n, &[16.0])?,
            torque_limit: c.torque_limit(),
        };
        Ok(Box::new(ComputedTorque::new(baseline_model(&self.model, c.model, c.scenario.seed)?, cfg)?))
    }
}
