//! Joint-space controllers: time-delay estimation and the controllers built on it (IBS/TDC,
//! AISMC, ASMC/TSMC), and the model-based baselines (ABS, computed torque) and PD. Each tracks a
//! joint reference and is re-exported at the crate root (`tdectl_control::aismc`, …).

pub mod abs;
pub mod aismc;
pub mod asmc;
pub mod computed_torque;
pub mod ibs;
pub mod pd;
pub mod tde;
pub mod tde_adaptive;
pub mod tde_inertia;
