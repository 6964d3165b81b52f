use std::path::Path;
use tdectl_franka::wire::{encode_command, COMMAND_SIZE};
use tdectl_franka::{ControllerMode, MotionGeneratorMode, RobotMode, RobotState, STATE_SIZE};

fn data(name: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)).expect("fixture")
}

fn json(name: &str) -> serde_json::Value {
    serde_json::from_slice(&data(name)).expect("fixture json")
}

fn array(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key].as_array().unwrap_or_else(|| panic!("{key}")).iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn a_state_packed_by_franky_sim_decodes_field_by_field() {
    let bytes = data("state_v10.bin");
    assert_eq!(bytes.len(), STATE_SIZE);
    let e = json("state_v10.json");
    let mut s = RobotState::default();
    s.decode_into(&bytes).unwrap();
    assert_eq!(s.message_id, e["message_id"].as_u64().unwrap());
    for (key, got) in [
        ("q", &s.q[..]),
        ("q_d", &s.q_d[..]),
        ("dq", &s.dq[..]),
        ("tau_J", &s.tau_j[..]),
        ("tau_J_d", &s.tau_j_d[..]),
        ("dtau_J", &s.dtau_j[..]),
        ("tau_ext_hat_filtered", &s.tau_ext_hat_filtered[..]),
        ("theta", &s.theta[..]),
        ("dtheta", &s.dtheta[..]),
        ("O_T_EE", &s.o_t_ee[..]),
    ] {
        assert_eq!(got, &array(&e, key)[..], "{key}");
    }
    assert_eq!(s.control_command_success_rate, e["control_command_success_rate"].as_f64().unwrap());
    let set =
        |f: &[bool; 41]| f.iter().enumerate().filter(|(_, &b)| b).map(|(i, _)| i as u64).collect::<Vec<_>>();
    let want = |k: &str| e[k].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect::<Vec<_>>();
    assert_eq!(set(&s.errors), want("errors"));
    assert_eq!(set(&s.reflex_reason), want("reflex_reason"));
    assert_eq!(s.robot_mode, RobotMode::Reflex);
    assert_eq!(s.controller_mode, ControllerMode::ExternalController);
    assert_eq!(s.motion_generator_mode, MotionGeneratorMode::None);
    assert_eq!(RobotState::names(&s.errors), "joint_velocity_violation, communication_constraints_violation");
    assert_eq!(RobotState::names(&s.reflex_reason), "joint_reflex");
}

#[test]
fn a_state_of_another_size_or_with_an_undefined_mode_is_malformed_and_leaves_the_state_unchanged() {
    let bytes = data("state_v10.bin");
    let mut s = RobotState::default();
    for n in [0, 100, STATE_SIZE - 1, STATE_SIZE + 1] {
        let mut b = bytes.clone();
        b.resize(n, 0);
        let e = s.decode_into(&b).unwrap_err().to_string();
        assert!(e.contains(&format!("{n} bytes")) && e.contains("1377"), "{e}");
        assert_eq!(s, RobotState::default());
    }
    let mut b = bytes.clone();
    b[tdectl_franka::state::TRAILER.4] = 7;
    let e = s.decode_into(&b).unwrap_err().to_string();
    assert!(e.contains("robot_mode 7"), "{e}");
    assert_eq!(s, RobotState::default());
}

#[test]
fn a_torque_command_is_byte_for_byte_the_one_franky_sim_packs() {
    let want = data("command_v10.bin");
    let e = json("command_v10.json");
    let tau: Vec<f64> = array(&e, "tau_J_d");
    let mut out = [0u8; COMMAND_SIZE];
    encode_command(&mut out, e["message_id"].as_u64().unwrap(), &tau.try_into().unwrap(), true);
    assert_eq!(&out[..], &want[..]);
}
