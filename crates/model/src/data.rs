//! `Data`: the preallocated workspace of the algorithms, one per thread, sized for one `Model`.

use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Placement};
use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector6};

/// Workspace and results of the algorithms. Create once per model (and thread); no algorithm
/// allocates after that. Results stay valid until the next call that writes them.
#[derive(Clone, Debug)]
pub struct Data {
    /// Body placement in its parent body frame (`liMi` in Pinocchio).
    pub li_m_i: Vec<Placement>,
    /// Body placement in the world frame (`oMi`).
    pub o_m_i: Vec<Placement>,
    /// Body twist in the body frame.
    pub v: Vec<Motion>,
    /// Body spatial acceleration in the body frame (includes −gravity in RNEA).
    pub a: Vec<Motion>,
    /// Body force in the body frame (RNEA backward pass).
    pub f: Vec<Force>,
    /// Composite rigid-body inertia of each subtree, body frame (CRBA).
    pub ycrb: Vec<Inertia>,
    /// Joint torques from `rnea`.
    pub tau: DVector<f64>,
    /// Nonlinear effects h(q, q̇) = C(q, q̇)q̇ + g(q).
    pub nle: DVector<f64>,
    /// Generalized gravity g(q).
    pub g: DVector<f64>,
    /// Joint accelerations from `aba`.
    pub ddq: DVector<f64>,
    /// Joint-space inertia matrix M(q) (full, symmetric).
    pub m: DMatrix<f64>,
    /// Coriolis matrix C(q, q̇).
    pub c: DMatrix<f64>,
    /// Frame Jacobian, 6×n, LOCAL_WORLD_ALIGNED.
    pub jacobian: Matrix6xX<f64>,
    // ABA workspace.
    pub(crate) ia: Vec<Matrix6<f64>>,
    /// Whether `ia[i]` holds this call's articulated inertia (else it is the body's rigid one).
    pub(crate) ia_written: Vec<bool>,
    pub(crate) pa: Vec<Vector6<f64>>,
    pub(crate) u: Vec<Vector6<f64>>,
    pub(crate) d: Vec<f64>,
    pub(crate) uu: Vec<f64>,
    pub(crate) cc: Vec<Motion>,
    // Coriolis-matrix workspace, world frame.
    pub(crate) o_v: Vec<Motion>,
    pub(crate) o_inertia: Vec<Matrix6<f64>>,
    pub(crate) o_b: Vec<Matrix6<f64>>,
    pub(crate) o_s: Vec<Vector6<f64>>,
    pub(crate) o_sdot: Vec<Vector6<f64>>,
}

impl Data {
    /// A workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        Self {
            li_m_i: vec![Placement::identity(); n],
            o_m_i: vec![Placement::identity(); n],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            ycrb: vec![Inertia::zero(); n],
            tau: DVector::zeros(n),
            nle: DVector::zeros(n),
            g: DVector::zeros(n),
            ddq: DVector::zeros(n),
            m: DMatrix::zeros(n, n),
            c: DMatrix::zeros(n, n),
            jacobian: Matrix6xX::zeros(n),
            ia: vec![Matrix6::zeros(); n],
            ia_written: vec![false; n],
            pa: vec![Vector6::zeros(); n],
            u: vec![Vector6::zeros(); n],
            d: vec![0.0; n],
            uu: vec![0.0; n],
            cc: vec![Motion::zero(); n],
            o_v: vec![Motion::zero(); n],
            o_inertia: vec![Matrix6::zeros(); n],
            o_b: vec![Matrix6::zeros(); n],
            o_s: vec![Vector6::zeros(); n],
            o_sdot: vec![Vector6::zeros(); n],
        }
    }
}
