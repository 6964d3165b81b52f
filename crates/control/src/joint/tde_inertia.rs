//! The TDE inertia read from a model each step — a labelled diagnostic, not the dissertation's
//! method.
//!
//! Every TDE controller ends in τ = τ₀ + M̄ (v − q̈₀) ((2.3), (A.7)): it plans with ḡ = M̄⁻¹ a
//! change of acceleration v − q̈₀ = ḡ (τ − τ₀) and realises it with the constant diagonal M̄.
//! The diagnostic keeps the controller's plan and realises the same change with a model's
//! inertia M̂(q) instead. With M̂ = M (the plant's own model) the TDE identity q̈ = q̈₀ + ḡ Δτ the
//! controller plans with holds up to the one-sample delay, whatever ḡ is: the run shows what the
//! method does when the TDE condition (App. A.2) is met by construction.
//!
//! Two ways in, one meaning:
//! - IBS/TDC, AISMC, ASMC/TSMC and TDEOSF compute v explicitly:
//!   [`WithTdeModel::with_tde_model`](crate::tde::WithTdeModel) makes their [`Tde`](crate::tde::Tde)
//!   realise τ = τ₀ + M̂(q)(v − q̈₀) before their torque clamp;
//! - IMPC and HIMPC plan torque increments Δτ_c under constraints: [`ModelInertia`] wraps them
//!   and applies τ = τ₀ + M̂(q) ḡ Δτ_c. Their torque limits stay constraints on the plan τ₀ + Δτ_c;
//!   the realised command is clamped to the same limits again, and `mhat_clamped` says when
//!   that second clamp acted.

use crate::common::{check_positive, clamp_torque};
use crate::error::ControlResult;
use crate::interface::{Controller, Measurement, QpSnapshot, ReferenceSample};
use crate::tde::Tde;
use nalgebra::DVector;

/// Parameters of [`ModelInertia`].
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInertiaConfig {
    /// The wrapped controller's ḡ = M̄⁻¹ (diagonal), 1/(kg·m²) per joint.
    pub g_bar: Vec<f64>,
    /// Torque limits, N·m (> 0).
    pub torque_limit: Vec<f64>,
}

/// A predictive TDE controller whose planned increment M̂(q) of a model realises (module docs).
/// Its name, diagnostics, preview and QPs are the wrapped controller's, plus `mhat_clamped`.
pub struct ModelInertia {
    inner: Box<dyn Controller>,
    /// ḡ and M̂(q): realises the plan as [`Tde::realise`] does for the other TDE controllers.
    tde: Tde,
    limit: Vec<f64>,
    /// τ_c − τ₀: the increment the wrapped controller planned.
    increment: DVector<f64>,
    tau: DVector<f64>,
    clamped: bool,
}

impl ModelInertia {
    /// Wrap `inner` (a TDE controller built with `c.g_bar`); M̂(q) comes from `model`.
    pub fn new(
        inner: Box<dyn Controller>,
        model: impl Into<crate::tde::TdeModel>,
        c: ModelInertiaConfig,
    ) -> ControlResult<Self> {
        let n = inner.nv();
        check_positive("g_bar", &c.g_bar, n, false)?;
        check_positive("torque_limit", &c.torque_limit, n, false)?;
        let tde = Tde::new(&c.g_bar)?.with_model(model)?;
        Ok(Self {
            inner,
            tde,
            limit: c.torque_limit,
            increment: DVector::zeros(n),
            tau: DVector::zeros(n),
            clamped: false,
        })
    }
}

impl Controller for ModelInertia {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn nv(&self) -> usize {
        self.tau.len()
    }

    fn reset(&mut self) {
        self.tde.reset();
        self.inner.reset();
        self.increment.fill(0.0);
        self.tau.fill(0.0);
        self.clamped = false;
    }

    fn step(&mut self, meas: &Measurement, reference: &ReferenceSample) -> ControlResult<&DVector<f64>> {
        let planned = self.inner.step(meas, reference)?;
        self.increment.copy_from(planned);
        self.increment -= &meas.tau_prev;
        // v = q̈₀ plus the increment through ḡ: τ = τ₀ + M̂(q) ḡ (τ_c − τ₀).
        self.tde.realise(meas, &meas.a, &[&self.increment], &mut self.tau)?;
        self.clamped = clamp_torque(&mut self.tau, &self.limit, &meas.tau_prev);
        Ok(&self.tau)
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v = self.inner.diagnostic_names();
        v.push("mhat_clamped".into());
        v
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let k = out.len() - 1;
        self.inner.diagnostics(&mut out[..k]);
        out[k] = f64::from(u8::from(self.clamped));
    }

    fn preview(&self) -> usize {
        self.inner.preview()
    }

    fn visit_qps(&self, visit: &mut dyn FnMut(&QpSnapshot<'_>)) {
        self.inner.visit_qps(visit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ibs::{Ibs, TdcConfig};
    use crate::interface::JointTarget;
    use tdectl_model::{crba, robots, Data};

    fn tdc(g_bar: &[f64]) -> Box<dyn Controller> {
        let cfg = TdcConfig {
            g_bar: g_bar.to_vec(),
            kp: vec![64.0; 3],
            kd: vec![16.0; 3],
            torque_limit: vec![1e3; 3],
        };
        Box::new(Ibs::tdc(cfg).unwrap())
    }

    fn measurement() -> Measurement {
        let mut m = Measurement::zeros(3);
        m.q.copy_from_slice(&[0.3, -0.6, 0.9]);
        m.v.copy_from_slice(&[0.1, 0.2, -0.1]);
        m.a.copy_from_slice(&[0.5, -1.0, 2.0]);
        m.tau_prev.copy_from_slice(&[3.0, -2.0, 1.0]);
        m
    }

    #[test]
    fn realises_the_planned_acceleration_with_the_models_inertia() {
        let model = robots::load("planar3").unwrap();
        let g = [14.0, 32.0, 80.0];
        let cfg = ModelInertiaConfig { g_bar: g.to_vec(), torque_limit: vec![1e3; 3] };
        let mut wrapped = ModelInertia::new(tdc(&g), model.clone(), cfg).unwrap();
        let mut plain = tdc(&g);
        let meas = measurement();
        let r = ReferenceSample::joint(0.0, JointTarget::zeros(3));
        let tau_c = plain.step(&meas, &r).unwrap().clone();
        let tau = wrapped.step(&meas, &r).unwrap().clone();
        assert_eq!(wrapped.name(), "tdc");
        // M̂⁻¹ (τ − τ₀) is the change of acceleration TDC planned, ḡ (τ_c − τ₀) = v − q̈₀.
        let mut data = Data::new(&model);
        let m = crba(&model, &mut data, meas.q.as_slice()).unwrap().clone();
        let dv = m.lu().solve(&(&tau - &meas.tau_prev)).unwrap();
        for i in 0..3 {
            let planned = g[i] * (tau_c[i] - meas.tau_prev[i]);
            assert!(
                (dv[i] - planned).abs() < 1e-9 * (1.0 + planned.abs()),
                "joint {i}: {} vs {planned}",
                dv[i]
            );
        }
    }

    #[test]
    fn clamps_the_realised_torque_and_reports_it() {
        let model = robots::load("planar3").unwrap();
        let g = [14.0, 32.0, 80.0];
        let cfg = ModelInertiaConfig { g_bar: g.to_vec(), torque_limit: vec![3.5; 3] };
        let mut w = ModelInertia::new(tdc(&g), model, cfg).unwrap();
        let mut meas = measurement();
        meas.q[0] = 2.0;
        let r = ReferenceSample::joint(0.0, JointTarget::zeros(3));
        let tau = w.step(&meas, &r).unwrap().clone();
        assert!(tau.iter().all(|t| t.is_finite() && t.abs() <= 3.5), "{tau}");
        let mut d = vec![0.0; w.diagnostic_names().len()];
        w.diagnostics(&mut d);
        assert_eq!(d.last().copied(), Some(1.0));
        assert_eq!(w.diagnostic_names().last().map(String::as_str), Some("mhat_clamped"));
    }

    #[test]
    fn refuses_a_model_of_another_size_and_bad_gains() {
        let iiwa = robots::load("iiwa14").unwrap();
        let cfg = ModelInertiaConfig { g_bar: vec![14.0; 3], torque_limit: vec![1.0; 3] };
        let err = ModelInertia::new(tdc(&[14.0; 3]), iiwa, cfg.clone()).err().unwrap().to_string();
        assert!(err.contains("model") && err.contains("7 joints"), "{err}");
        let planar = robots::load("planar3").unwrap();
        let bad = ModelInertiaConfig { g_bar: vec![14.0, 0.0, 1.0], ..cfg };
        let err = ModelInertia::new(tdc(&[14.0; 3]), planar, bad).err().unwrap().to_string();
        assert!(err.contains("g_bar[1]"), "{err}");
    }

    #[test]
    fn a_tde_with_a_model_realises_v_with_its_inertia_before_the_clamp() {
        use crate::tde::WithTdeModel;
        let model = robots::load("planar3").unwrap();
        let meas = measurement();
        let r = ReferenceSample::joint(0.0, JointTarget::zeros(3));
        let mut data = Data::new(&model);
        let m = crba(&model, &mut data, meas.q.as_slice()).unwrap().clone();
        // TDC's v − q̈₀ does not depend on ḡ; with M̂ = M neither does τ, clamped or not.
        let mut taus = Vec::new();
        for (g, limit) in [(14.0, 1e3), (0.05, 1e3), (14.0, 2.0), (0.05, 2.0)] {
            let cfg = TdcConfig {
                g_bar: vec![g; 3],
                kp: vec![64.0; 3],
                kd: vec![16.0; 3],
                torque_limit: vec![limit; 3],
            };
            let mut c = Ibs::tdc(cfg).unwrap().with_tde_model(model.clone()).unwrap();
            taus.push(c.step(&meas, &r).unwrap().clone());
        }
        assert!((&taus[0] - &taus[1]).amax() < 1e-9, "{} vs {}", taus[0], taus[1]);
        assert!((&taus[2] - &taus[3]).amax() < 1e-12, "{} vs {}", taus[2], taus[3]);
        assert!(taus[2].amax() <= 2.0 && taus[0].amax() > 2.0, "{}", taus[0]);
        // And it is τ₀ + M (v − q̈₀) with TDC's v.
        let v: Vec<f64> = (0..3).map(|i| -16.0 * meas.v[i] - 64.0 * meas.q[i]).collect();
        let dv = DVector::from_iterator(3, (0..3).map(|i| v[i] - meas.a[i]));
        let expect = &meas.tau_prev + &m * dv;
        assert!((&taus[0] - &expect).amax() < 1e-9, "{} vs {expect}", taus[0]);
    }
}
