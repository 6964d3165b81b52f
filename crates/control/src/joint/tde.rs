//! Time-delay estimation (App. A, (A.4)–(A.7); written out for tasks in (4.5)–(4.12)).
//!
//! The unknown dynamics H(q, q̇, q̈) = (M − M̄)q̈ + C q̇ + g + F of M̄ q̈ + H = τ are taken from the
//! previous sample: Ĥ = τ₀ − M̄ q̈₀. The plant then reads as the incremental system
//! q̈ = q̈₀ + ḡ Δτ + ε, with Δτ = τ − τ₀ and ḡ = M̄⁻¹ the only tuned quantity; a desired
//! acceleration v is met by τ = τ₀ + M̄ (v − q̈₀).

use crate::common::check_positive;
use crate::error::{ControlError, ControlResult};
use crate::interface::Measurement;
use crate::tde_adaptive::{AdaptiveInertia, AdaptiveSettings};
use nalgebra::{DMatrix, DVector};
use tdectl_model::{crba, Data, Model};

/// The TDE gain ḡ = M̄⁻¹ (diagonal), shared by every TDE controller, and the inertia that
/// realises a desired acceleration: M̄ (the dissertation's) or, as a labelled diagnostic,
/// M̂(q) of a model ([`Tde::with_model`], [`crate::tde_inertia`]).
#[derive(Clone, Debug)]
pub struct Tde {
    /// ḡ, 1/(kg·m²) per joint.
    g_bar: DVector<f64>,
    /// M̄ = ḡ⁻¹.
    m_bar: DVector<f64>,
    /// M̂(q) or the adaptive estimate in place of M̄, when set.
    model: Option<Realiser>,
}

/// What realises the increments in place of the constant M̄.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum InertiaPart {
    /// The whole matrix M̂(q).
    #[default]
    Full,
    /// Its diagonal only: a configuration-aware M̄(q), decoupled as the dissertation's is.
    Diagonal,
    /// No model: a diagonal M̄ estimated online from the increments
    /// ([`crate::tde_adaptive`]); the model is not read.
    Adaptive(AdaptiveSettings),
}

/// A model whose M̂(q) (or its diagonal) realises a TDE controller's increments in place of M̄.
#[derive(Clone, Debug)]
pub struct TdeModel {
    /// The model (nominal, identified or exact).
    pub model: Model,
    /// The whole M̂(q) or its diagonal.
    pub part: InertiaPart,
}

impl From<Model> for TdeModel {
    /// The whole M̂(q) of `model`.
    fn from(model: Model) -> Self {
        Self { model, part: InertiaPart::Full }
    }
}

/// What realises the increments: a model's M̂(q) (or its diagonal), or the adaptive estimate.
#[derive(Clone, Debug)]
enum Realiser {
    Model(Box<ModelInertiaState>),
    Adaptive(Box<AdaptiveInertia>),
}

/// The model whose M̂(q) realises the increments, with its preallocated buffers.
#[derive(Clone, Debug)]
struct ModelInertiaState {
    model: Model,
    diagonal: bool,
    data: Data,
    /// v − q̈₀ (+ ḡ τ_extra): the change of acceleration to realise.
    dv: DVector<f64>,
}

impl Tde {
    /// From the diagonal of ḡ (all > 0).
    pub fn new(g_bar: &[f64]) -> ControlResult<Self> {
        check_positive("g_bar", g_bar, g_bar.len(), false)?;
        let g = DVector::from_column_slice(g_bar);
        let m = g.map(|x| 1.0 / x);
        Ok(Self { g_bar: g, m_bar: m, model: None })
    }

    /// The same ḡ for planning, with M̂(q) of `model` (or its diagonal) realising the increments
    /// ([`Tde::realise`]): not the dissertation's method.
    pub fn with_model(mut self, model: impl Into<TdeModel>) -> ControlResult<Self> {
        let TdeModel { model, part } = model.into();
        if model.nv() != self.nv() {
            return Err(ControlError::Parameter {
                field: "model".into(),
                value: format!("{} joints", model.nv()),
                reason: format!("the controller has {} joints", self.nv()),
            });
        }
        self.model = Some(match part {
            InertiaPart::Adaptive(settings) => {
                let m0: Vec<f64> = self.m_bar.iter().copied().collect();
                Realiser::Adaptive(Box::new(AdaptiveInertia::new(settings, &m0)?))
            }
            part => {
                let data = Data::new(&model);
                let diagonal = part == InertiaPart::Diagonal;
                Realiser::Model(Box::new(ModelInertiaState {
                    model,
                    diagonal,
                    data,
                    dv: DVector::zeros(self.nv()),
                }))
            }
        });
        Ok(self)
    }

    /// Whether M̂(q) of a model (or the adaptive estimate) realises the increments.
    pub fn uses_model(&self) -> bool {
        self.model.is_some()
    }

    /// The adaptive estimate's M̄ per joint, when it realises the increments.
    pub fn adaptive_m_bar(&self) -> Option<&[f64]> {
        match &self.model {
            Some(Realiser::Adaptive(a)) => Some(a.m_bar()),
            _ => None,
        }
    }

    /// Forget what the adaptive estimate learned (a controller's reset).
    pub fn reset(&mut self) {
        if let Some(Realiser::Adaptive(a)) = self.model.as_mut() {
            a.reset();
        }
    }

    /// τ = τ₀ + M̄ (v − q̈₀) + Σ τ_extra into `tau` ((2.3), (A.7)), where each τ_extra is a
    /// torque the controller planned through ḡ (AISMC's nominal and switching terms), added in
    /// order. With a model: τ = τ₀ + M̂(q) (v − q̈₀ + ḡ Σ τ_extra), the same change of
    /// acceleration.
    pub fn realise(
        &mut self,
        meas: &Measurement,
        v: &DVector<f64>,
        extra: &[&DVector<f64>],
        tau: &mut DVector<f64>,
    ) -> ControlResult<()> {
        let st = match self.model.as_mut() {
            None => {
                for i in 0..tau.len() {
                    tau[i] = meas.tau_prev[i] + self.m_bar[i] * (v[i] - meas.a[i]);
                    for e in extra {
                        tau[i] += e[i];
                    }
                }
                return Ok(());
            }
            Some(Realiser::Adaptive(ad)) => {
                ad.observe(meas.a.as_slice(), meas.tau_prev.as_slice());
                let m = ad.m_bar();
                for i in 0..tau.len() {
                    let mut dv = v[i] - meas.a[i];
                    for e in extra {
                        dv += self.g_bar[i] * e[i];
                    }
                    tau[i] = meas.tau_prev[i] + m[i] * dv;
                }
                return Ok(());
            }
            Some(Realiser::Model(st)) => st,
        };
        for i in 0..tau.len() {
            st.dv[i] = v[i] - meas.a[i];
            for e in extra {
                st.dv[i] += self.g_bar[i] * e[i];
            }
        }
        let m: &DMatrix<f64> = crba(&st.model, &mut st.data, meas.q.as_slice())?;
        for i in 0..tau.len() {
            tau[i] = meas.tau_prev[i]
                + if st.diagonal {
                    m[(i, i)] * st.dv[i]
                } else {
                    (0..tau.len()).map(|k| m[(i, k)] * st.dv[k]).sum::<f64>()
                };
        }
        Ok(())
    }

    /// ḡ.
    pub fn g_bar(&self) -> &DVector<f64> {
        &self.g_bar
    }

    /// M̄ = ḡ⁻¹.
    pub fn m_bar(&self) -> &DVector<f64> {
        &self.m_bar
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.g_bar.len()
    }

    /// The TDE of the lumped dynamics, Ĥ = τ₀ − M̄ q̈₀, into `out` (for diagnostics and tests).
    pub fn estimate(&self, meas: &Measurement, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = meas.tau_prev[i] - self.m_bar[i] * meas.a[i];
        }
    }
}

/// A TDE controller whose increments M̂(q) of a model can realise in place of M̄
/// ([`Tde::with_model`]): IBS/TDC, AISMC, ASMC/TSMC, TDEOSF. (IMPC and HIMPC plan torques under
/// constraints and take the wrapper [`crate::tde_inertia::ModelInertia`].)
pub trait WithTdeModel: Sized {
    /// The controller with M̂(q) of `model` (or its diagonal) realising its increments: not the
    /// dissertation's method.
    fn with_tde_model(self, model: impl Into<TdeModel>) -> ControlResult<Self>;
}
