//! No algorithm allocates once `Data` exists: a counting global allocator around the calls.

use tdectl_model::*;
use tdectl_testkit::allocations_in;

fn exercise(name: &str) {
    let mut model = robots::load(name).unwrap();
    let tool = model.frame_id(robots::tool_frame(name).unwrap()).unwrap();
    let mut data = Data::new(&model);
    let n = model.nv();
    let q: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.2).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.3 - 0.05 * i as f64).collect();
    let a: Vec<f64> = (0..n).map(|i| 0.5 * (i as f64).sin()).collect();
    let payload = Payload::point_mass(0.5).unwrap();
    // Warm up once (nothing here should be lazy, but be fair to the allocator).
    let _ = rnea(&model, &mut data, &q, &v, &a).unwrap();
    let count = allocations_in(|| {
        for _ in 0..10 {
            rnea(&model, &mut data, &q, &v, &a).unwrap();
            crba(&model, &mut data, &q).unwrap();
            nonlinear_effects(&model, &mut data, &q, &v).unwrap();
            gravity_torque(&model, &mut data, &q).unwrap();
            coriolis_matrix(&model, &mut data, &q, &v).unwrap();
            aba(&model, &mut data, &q, &v, &a).unwrap();
            forward_kinematics(&model, &mut data, &q).unwrap();
            let _ = frame_placement(&model, &data, tool).unwrap();
            frame_jacobian(&model, &mut data, &q, tool).unwrap();
            frame_jdot_qdot(&model, &mut data, &q, &v, tool).unwrap();
            kinetic_energy(&model, &mut data, &q, &v).unwrap();
            potential_energy(&model, &mut data, &q).unwrap();
            let id = model.attach_payload(tool, payload).unwrap();
            rnea(&model, &mut data, &q, &v, &a).unwrap();
            model.detach_payload(id).unwrap();
            // Rejected input must not allocate either (errors carry static field names).
            assert!(rnea(&model, &mut data, &q[..n - 1], &v, &a).is_err());
        }
    });
    assert_eq!(count, 0, "{name}: {count} allocations in the algorithm calls");
}

#[test]
fn no_allocation_after_data_exists() {
    exercise("planar3");
    exercise("iiwa14");
    // The counter works: an allocation is seen.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
}
