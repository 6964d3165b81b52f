//! Time-delay estimation (App. A, (A.4)–(A.7); written out for tasks in (4.5)–(4.12)).
//!
//! The unknown dynamics H(q, q̇, q̈) = (M − M̄)q̈ + C q̇ + g + F of M̄ q̈ + H = τ are taken from the
//! previous sample: Ĥ = τ₀ − M̄ q̈₀. The plant then reads as the incremental system
//! q̈ = q̈₀ + ḡ Δτ + ε, with Δτ = τ − τ₀ and ḡ = M̄⁻¹ the only tuned quantity; a desired
//! acceleration v is met by τ = τ₀ + M̄ (v − q̈₀).

use crate::common::check_positive;
use crate::error::{ControlError, ControlResult};
use crate::interface::Measurement;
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
    /// M̂(q) in place of M̄, when set.
    model: Option<Box<ModelInertiaState>>,
}

/// Which part of M̂(q) realises the increments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum InertiaPart {
    /// The whole matrix.
    #[default]
    Full,
    /// Its diagonal only: a configuration-aware M̄(q), decoupled as the dissertation's is.
    Diagonal,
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

/// The model whose M̂(q) realises the increments, with its preallocated buffers.
#[derive(Clone, Debug)]
struct ModelInertiaState {
    model: Model,
    part: InertiaPart,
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
        let data = Data::new(&model);
        self.model = Some(Box::new(ModelInertiaState { model, part, data, dv: DVector::zeros(self.nv()) }));
        Ok(self)
    }

    /// Whether M̂(q) of a model realises the increments.
    pub fn uses_model(&self) -> bool {
        self.model.is_some()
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
        let Some(st) = self.model.as_mut() else {
            for i in 0..tau.len() {
                tau[i] = meas.tau_prev[i] + self.m_bar[i] * (v[i] - meas.a[i]);
                for e in extra {
                    tau[i] += e[i];
                }
            }
            return Ok(());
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
                + match st.part {
                    InertiaPart::Full => (0..tau.len()).map(|k| m[(i, k)] * st.dv[k]).sum::<f64>(),
                    InertiaPart::Diagonal => m[(i, i)] * st.dv[i],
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
