//! The robot state of research-interface version 10, decoded from its 1377 bytes into a
//! caller-owned [`RobotState`] (every value widened from f32 to f64).

use crate::error::{FrankaError, FrankaResult};
use crate::wire::STATE_SIZE;

/// The 41 error and reflex flags, in the order of `research_interface::robot::Error`.
pub const ERROR_NAMES: [&str; 41] = [
    "joint_position_limits_violation",
    "cartesian_position_limits_violation",
    "self_collision_avoidance_violation",
    "joint_velocity_violation",
    "cartesian_velocity_violation",
    "force_control_safety_violation",
    "joint_reflex",
    "cartesian_reflex",
    "max_goal_pose_deviation_violation",
    "max_path_pose_deviation_violation",
    "cartesian_velocity_profile_safety_violation",
    "joint_position_motion_generator_start_pose_invalid",
    "joint_motion_generator_position_limits_violation",
    "joint_motion_generator_velocity_limits_violation",
    "joint_motion_generator_velocity_discontinuity",
    "joint_motion_generator_acceleration_discontinuity",
    "cartesian_position_motion_generator_start_pose_invalid",
    "cartesian_motion_generator_elbow_limit_violation",
    "cartesian_motion_generator_velocity_limits_violation",
    "cartesian_motion_generator_velocity_discontinuity",
    "cartesian_motion_generator_acceleration_discontinuity",
    "cartesian_motion_generator_elbow_sign_inconsistent",
    "cartesian_motion_generator_start_elbow_invalid",
    "force_controller_desired_force_tolerance_violation",
    "start_elbow_sign_inconsistent",
    "communication_constraints_violation",
    "power_limit_violation",
    "cartesian_motion_generator_joint_position_limits_violation",
    "cartesian_motion_generator_joint_velocity_limits_violation",
    "cartesian_motion_generator_joint_velocity_discontinuity",
    "cartesian_motion_generator_joint_acceleration_discontinuity",
    "cartesian_position_motion_generator_invalid_frame",
    "controller_torque_discontinuity",
    "joint_p2p_insufficient_torque_for_planning",
    "tau_j_range_violation",
    "instability_detected",
    "joint_move_in_wrong_direction",
    "cartesian_spline_motion_generator_violation",
    "joint_via_motion_generator_planning_joint_limit_violation",
    "base_acceleration_initialization_timeout",
    "base_acceleration_invalid_reading",
];

/// The robot's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RobotMode {
    /// Another mode.
    #[default]
    Other,
    /// Ready, nothing running.
    Idle,
    /// A motion (here: the external controller) is running.
    Move,
    /// Hand guiding.
    Guiding,
    /// A reflex stopped the robot.
    Reflex,
    /// The user stop is pressed.
    UserStopped,
    /// Error recovery in progress.
    AutomaticErrorRecovery,
}

/// Which controller the robot runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ControllerMode {
    /// The robot's joint impedance controller.
    JointImpedance,
    /// Its Cartesian impedance controller.
    CartesianImpedance,
    /// The client's torques.
    ExternalController,
    /// None of these (idle).
    #[default]
    Other,
}

/// Which motion generator the robot runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MotionGeneratorMode {
    /// None running.
    #[default]
    Idle,
    /// Joint positions.
    JointPosition,
    /// Joint velocities.
    JointVelocity,
    /// Cartesian pose.
    CartesianPosition,
    /// Cartesian velocity.
    CartesianVelocity,
    /// Torque control without a motion generator (version 10).
    None,
}

/// The fields of a state a torque controller and its safety checks use, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    /// The robot's cycle counter (one per millisecond).
    pub message_id: u64,
    /// Measured joint positions, rad.
    pub q: [f64; 7],
    /// Desired joint positions, rad.
    pub q_d: [f64; 7],
    /// Measured joint velocities, rad/s.
    pub dq: [f64; 7],
    /// Measured link-side joint torques, N·m.
    pub tau_j: [f64; 7],
    /// The torque command the robot applied, without gravity, N·m.
    pub tau_j_d: [f64; 7],
    /// Derivative of the measured torques, N·m/s.
    pub dtau_j: [f64; 7],
    /// Filtered external torque estimate, N·m.
    pub tau_ext_hat_filtered: [f64; 7],
    /// Motor-side positions, rad.
    pub theta: [f64; 7],
    /// Motor-side velocities, rad/s.
    pub dtheta: [f64; 7],
    /// The end-effector pose in the base frame, column-major 4×4.
    pub o_t_ee: [f64; 16],
    /// Active errors ([`ERROR_NAMES`]).
    pub errors: [bool; 41],
    /// The errors that caused the last reflex.
    pub reflex_reason: [bool; 41],
    /// Robot mode.
    pub robot_mode: RobotMode,
    /// Controller mode.
    pub controller_mode: ControllerMode,
    /// Motion generator mode.
    pub motion_generator_mode: MotionGeneratorMode,
    /// Share of the commands of the last period the robot received in time (0–1).
    pub control_command_success_rate: f64,
}

/// Where each f32 array starts (in f32 after the message id) and how long it is: the field order
/// of `research_interface::robot::RobotState`, version 10.
mod layout {
    pub const FIELDS: [(&str, usize); 41] = [
        ("O_T_EE", 16),
        ("O_T_EE_d", 16),
        ("F_T_EE", 16),
        ("EE_T_K", 16),
        ("F_T_NE", 16),
        ("NE_T_EE", 16),
        ("m_ee", 1),
        ("I_ee", 9),
        ("F_x_Cee", 3),
        ("m_load", 1),
        ("I_load", 9),
        ("F_x_Cload", 3),
        ("elbow", 2),
        ("elbow_d", 2),
        ("tau_J", 7),
        ("tau_J_d", 7),
        ("dtau_J", 7),
        ("q", 7),
        ("q_d", 7),
        ("dq", 7),
        ("dq_d", 7),
        ("ddq_d", 7),
        ("joint_contact", 7),
        ("cartesian_contact", 6),
        ("joint_collision", 7),
        ("cartesian_collision", 6),
        ("tau_ext_hat_filtered", 7),
        ("O_F_ext_hat_K", 6),
        ("K_F_ext_hat_K", 6),
        ("O_dP_EE_d", 6),
        ("O_ddP_O", 3),
        ("elbow_c", 2),
        ("delbow_c", 2),
        ("ddelbow_c", 2),
        ("O_T_EE_c", 16),
        ("O_dP_EE_c", 6),
        ("O_ddP_EE_c", 6),
        ("theta", 7),
        ("dtheta", 7),
        ("accelerometer_top", 18),
        ("accelerometer_bottom", 18),
    ];

    /// Byte offset of field `name` in the state.
    pub const fn offset(name: &str) -> usize {
        let mut at = 0;
        let mut i = 0;
        while i < FIELDS.len() {
            if eq(FIELDS[i].0, name) {
                return 8 + 4 * at;
            }
            at += FIELDS[i].1;
            i += 1;
        }
        panic!("no such state field");
    }

    /// Bytes of all the f32 fields.
    pub const fn floats_end() -> usize {
        let mut at = 0;
        let mut i = 0;
        while i < FIELDS.len() {
            at += FIELDS[i].1;
            i += 1;
        }
        8 + 4 * at
    }

    const fn eq(a: &str, b: &str) -> bool {
        let (a, b) = (a.as_bytes(), b.as_bytes());
        if a.len() != b.len() {
            return false;
        }
        let mut i = 0;
        while i < a.len() {
            if a[i] != b[i] {
                return false;
            }
            i += 1;
        }
        true
    }
}

impl Default for RobotState {
    fn default() -> Self {
        Self {
            message_id: 0,
            q: [0.0; 7],
            q_d: [0.0; 7],
            dq: [0.0; 7],
            tau_j: [0.0; 7],
            tau_j_d: [0.0; 7],
            dtau_j: [0.0; 7],
            tau_ext_hat_filtered: [0.0; 7],
            theta: [0.0; 7],
            dtheta: [0.0; 7],
            o_t_ee: [0.0; 16],
            errors: [false; 41],
            reflex_reason: [false; 41],
            robot_mode: RobotMode::default(),
            controller_mode: ControllerMode::default(),
            motion_generator_mode: MotionGeneratorMode::default(),
            control_command_success_rate: 0.0,
        }
    }
}

const MODES: usize = layout::floats_end();
const ERRORS: usize = MODES + 2;
const REFLEX: usize = ERRORS + 41;
const ROBOT_MODE: usize = REFLEX + 41;
const SUCCESS_RATE: usize = ROBOT_MODE + 1;
const _: () = assert!(SUCCESS_RATE + 4 == STATE_SIZE);

impl RobotState {
    /// Decode one UDP datagram into `self`. A datagram of another size, or a mode byte this
    /// version does not define, is [`FrankaError::Malformed`] (and `self` is left unchanged).
    pub fn decode_into(&mut self, b: &[u8]) -> FrankaResult<()> {
        if b.len() != STATE_SIZE {
            return Err(FrankaError::Malformed {
                what: "robot state",
                detail: format!("a UDP datagram of {} bytes; a version-10 state has {STATE_SIZE}", b.len()),
            });
        }
        let robot_mode = robot_mode(b[ROBOT_MODE])?;
        let controller_mode = controller_mode(b[MODES + 1])?;
        let motion_generator_mode = motion_generator_mode(b[MODES])?;
        self.message_id = u64::from_le_bytes(b[0..8].try_into().expect("8 bytes"));
        floats(b, layout::offset("q"), &mut self.q);
        floats(b, layout::offset("q_d"), &mut self.q_d);
        floats(b, layout::offset("dq"), &mut self.dq);
        floats(b, layout::offset("tau_J"), &mut self.tau_j);
        floats(b, layout::offset("tau_J_d"), &mut self.tau_j_d);
        floats(b, layout::offset("dtau_J"), &mut self.dtau_j);
        floats(b, layout::offset("tau_ext_hat_filtered"), &mut self.tau_ext_hat_filtered);
        floats(b, layout::offset("theta"), &mut self.theta);
        floats(b, layout::offset("dtheta"), &mut self.dtheta);
        floats(b, layout::offset("O_T_EE"), &mut self.o_t_ee);
        for i in 0..41 {
            self.errors[i] = b[ERRORS + i] != 0;
            self.reflex_reason[i] = b[REFLEX + i] != 0;
        }
        self.robot_mode = robot_mode;
        self.controller_mode = controller_mode;
        self.motion_generator_mode = motion_generator_mode;
        let mut rate = [0.0];
        floats(b, SUCCESS_RATE, &mut rate);
        self.control_command_success_rate = rate[0];
        Ok(())
    }

    /// Whether any error flag is set.
    pub fn has_errors(&self) -> bool {
        self.errors.iter().any(|&e| e)
    }

    /// The names of the set flags of `flags` (errors or reflex reasons), comma-separated.
    pub fn names(flags: &[bool; 41]) -> String {
        let v: Vec<&str> = ERROR_NAMES.iter().zip(flags).filter(|(_, &f)| f).map(|(n, _)| *n).collect();
        if v.is_empty() {
            "none".into()
        } else {
            v.join(", ")
        }
    }
}

fn floats(b: &[u8], at: usize, out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        let k = at + 4 * i;
        *o = f32::from_le_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]) as f64;
    }
}

fn bad_mode(what: &'static str, v: u8) -> FrankaError {
    FrankaError::Malformed { what: "robot state", detail: format!("{what} {v} is not defined in version 10") }
}

fn robot_mode(v: u8) -> FrankaResult<RobotMode> {
    use RobotMode::*;
    Ok(match v {
        0 => Other,
        1 => Idle,
        2 => Move,
        3 => Guiding,
        4 => Reflex,
        5 => UserStopped,
        6 => AutomaticErrorRecovery,
        v => return Err(bad_mode("robot_mode", v)),
    })
}

fn controller_mode(v: u8) -> FrankaResult<ControllerMode> {
    use ControllerMode::*;
    Ok(match v {
        0 => JointImpedance,
        1 => CartesianImpedance,
        2 => ExternalController,
        3 => Other,
        v => return Err(bad_mode("controller_mode", v)),
    })
}

fn motion_generator_mode(v: u8) -> FrankaResult<MotionGeneratorMode> {
    use MotionGeneratorMode::*;
    Ok(match v {
        0 => Idle,
        1 => JointPosition,
        2 => JointVelocity,
        3 => CartesianPosition,
        4 => CartesianVelocity,
        5 => None,
        v => return Err(bad_mode("motion_generator_mode", v)),
    })
}

/// Byte offsets of the decoded fields, for tests and fixtures that build states.
pub fn field_offset(name: &str) -> Option<usize> {
    layout::FIELDS.iter().any(|(n, _)| *n == name).then(|| layout::offset(name))
}

/// Byte offsets of the trailing bytes: (motion generator mode, controller mode, errors, reflex
/// reasons, robot mode, success rate).
pub const TRAILER: (usize, usize, usize, usize, usize, usize) =
    (MODES, MODES + 1, ERRORS, REFLEX, ROBOT_MODE, SUCCESS_RATE);
