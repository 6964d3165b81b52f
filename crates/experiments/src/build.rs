//! From scenario specs to the simulator's references and the initial configuration.

use crate::error::{ExperimentError, ExperimentResult};
use crate::scenario::{LoadedScenario, ReferenceSpec, Scenario};
use std::path::{Path, PathBuf};
use tdectl_model::Model;
use tdectl_sim::reference::{
    check_joint_limits, CartesianWaypoints, CsvTrajectory, JointSinusoid, JointWaypoints, PlanarCircleParams,
    Reference, Rt1, Rt2, Rt3, Rt4, Rt4Params, SetPoint, WaypointProfile,
};

fn robot_must_be(model: &Model, kind: &str, robot: &str, dof: usize) -> ExperimentResult<()> {
    if model.nv() != dof || model.frames().iter().all(|f| f.name != if dof == 3 { "ee" } else { "tcp" }) {
        return Err(ExperimentError::Scenario {
            key: "reference.kind".into(),
            value: format!("\"{kind}\""),
            reason: format!("defined for the built-in {robot} robot, not '{}'", model.name()),
        });
    }
    Ok(())
}

/// The reference a scenario names; joint references are checked against the joint limits.
pub fn build_reference(
    spec: &ReferenceSpec,
    model: &Model,
    base: &Path,
    duration: f64,
) -> ExperimentResult<Box<dyn Reference>> {
    let n = model.nv();
    let defaults = JointSinusoid::dissertation_default();
    let reference: Box<dyn Reference> = match spec {
        ReferenceSpec::JointSinusoid { center, amplitude, period, ramp } => {
            let center = center.clone().unwrap_or_else(|| defaults.center().to_vec());
            let amplitude = amplitude.clone().unwrap_or_else(|| defaults.amplitude().to_vec());
            for (key, v) in [("reference.center", &center), ("reference.amplitude", &amplitude)] {
                if v.len() != n {
                    return Err(ExperimentError::Scenario {
                        key: key.into(),
                        value: format!("{v:?}"),
                        reason: format!(
                            "needs {n} entries (the docs/ARCHITECTURE.md default is for planar3)"
                        ),
                    });
                }
            }
            Box::new(JointSinusoid::new(
                &center,
                &amplitude,
                period.unwrap_or(defaults.period()),
                ramp.unwrap_or(defaults.ramp()),
            )?)
        }
        ReferenceSpec::SetPoint { q } => {
            dim("reference.q", q, n)?;
            Box::new(SetPoint::new(q)?)
        }
        ReferenceSpec::JointWaypoints { times, positions, profile } => {
            for (i, p) in positions.iter().enumerate() {
                dim(&format!("reference.positions[{i}]"), p, n)?;
            }
            let profile: WaypointProfile = match profile {
                Some(p) => p.parse()?,
                None => WaypointProfile::MinimumJerk,
            };
            Box::new(JointWaypoints::new(times, positions, profile)?)
        }
        ReferenceSpec::CartesianWaypoints { frame, times, positions, axes } => {
            model.frame_id(frame)?;
            let axes = axes.clone().unwrap_or_else(|| vec![0, 1, 2]);
            let points: Vec<nalgebra::Vector3<f64>> =
                positions.iter().map(|p| nalgebra::Vector3::from(*p)).collect();
            Box::new(CartesianWaypoints::new(frame, times, &points, &axes)?)
        }
        ReferenceSpec::Csv { path } => {
            let p = if path.is_absolute() { path.clone() } else { base.join(path) };
            Box::new(CsvTrajectory::from_path(&p, n)?)
        }
        ReferenceSpec::Rt1 => {
            robot_must_be(model, "rt1", "planar3", 3)?;
            Box::new(Rt1::new()?)
        }
        ReferenceSpec::Rt2 => {
            robot_must_be(model, "rt2", "planar3", 3)?;
            Box::new(Rt2::new()?)
        }
        ReferenceSpec::Rt3 => {
            robot_must_be(model, "rt3", "planar3", 3)?;
            Box::new(Rt3::new()?)
        }
        ReferenceSpec::Rt4 { levels } => {
            robot_must_be(model, "rt4", "iiwa14", 7)?;
            match levels {
                None => Box::new(Rt4::new()?),
                Some(l) => Box::new(tdectl_sim::reference::UpToLevel::new(Box::new(Rt4::new()?), *l)?),
            }
        }
    };
    if reference.template().joint.is_some() {
        check_joint_limits(reference.as_ref(), model, duration)?;
    }
    Ok(reference)
}

fn dim(key: &str, v: &[f64], n: usize) -> ExperimentResult<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(ExperimentError::Scenario {
            key: key.into(),
            value: format!("{v:?}"),
            reason: format!("needs {n} entries, one per joint"),
        })
    }
}

/// `initial_q`, or where the reference starts.
pub fn initial_configuration(
    s: &Scenario,
    model: &Model,
    reference: &dyn Reference,
) -> ExperimentResult<Vec<f64>> {
    let n = model.nv();
    let q0 = match (&s.initial_q, &s.reference) {
        (Some(q), _) => q.clone(),
        (None, ReferenceSpec::Rt1) => PlanarCircleParams::rt1().q0.to_vec(),
        (None, ReferenceSpec::Rt2) => PlanarCircleParams::rt2().q0.to_vec(),
        (None, ReferenceSpec::Rt3) => vec![0.0; 3],
        (None, ReferenceSpec::Rt4 { .. }) => Rt4Params::default().q0.to_vec(),
        (None, _) => {
            let mut sample = reference.template();
            reference.sample(0.0, &mut sample);
            match sample.joint {
                Some(j) => j.q.as_slice().to_vec(),
                None => {
                    return Err(ExperimentError::Scenario {
                        key: "initial_q".into(),
                        value: "(missing)".into(),
                        reason: "required with a task-space reference".into(),
                    })
                }
            }
        }
    };
    dim("initial_q", &q0, n)?;
    for (i, (q, j)) in q0.iter().zip(model.joints()).enumerate() {
        if !(q.is_finite() && *q >= j.limits.lower && *q <= j.limits.upper) {
            return Err(ExperimentError::Scenario {
                key: format!("initial_q[{i}]"),
                value: format!("{q}"),
                reason: format!("outside joint '{}' limits [{}, {}]", j.name, j.limits.lower, j.limits.upper),
            });
        }
    }
    Ok(q0)
}

/// What a scenario makes its run read (the scenario file's folder, a URDF, a CSV reference): an
/// output directory must not hold any of them.
pub fn input_files(loaded: &LoadedScenario) -> Vec<PathBuf> {
    let s = &loaded.scenario;
    let base = &loaded.base_dir;
    let resolve = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { base.join(p) };
    // The scenario file is in `base_dir`: a target holds it exactly when it holds that folder.
    let mut files = vec![base.clone()];
    if tdectl_model::robots::urdf(&s.robot).is_none() {
        files.push(resolve(Path::new(&s.robot)));
    }
    if let ReferenceSpec::Csv { path } = &s.reference {
        files.push(resolve(path));
    }
    files
}
