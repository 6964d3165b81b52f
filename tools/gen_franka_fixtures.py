"""Wire fixtures of the Franka protocol (research interface 10) from franky-sim's own packers,
for crates/franka/tests: a robot state with a distinct value in every field (packed by
franky-sim's FrankaRobotState.pack_state) and a torque command (packed with its UDPCommand
struct), with the values each carries.

    target/pyvenv/bin/python tools/gen_franka_fixtures.py
"""
import dataclasses
import json
import struct
from pathlib import Path

from franky_sim.franka_robot_protocol import RobotMode, StateControllerMode, StateMotionGeneratorMode, UDPCommand
from franky_sim.franka_robot_state import FrankaRobotState

out = Path(__file__).resolve().parent.parent / "crates" / "franka" / "tests" / "data"
out.mkdir(parents=True, exist_ok=True)

# Every float field a distinct value exactly representable in f32: field index i, element j.
values = {}
for i, f in enumerate(dataclasses.fields(FrankaRobotState)):
    default = getattr(FrankaRobotState(), f.name)
    if isinstance(default, tuple) and default and isinstance(default[0], float):
        values[f.name] = tuple((i + 1) + j / 8.0 for j in range(len(default)))
    elif isinstance(default, float):
        values[f.name] = (i + 1) + 0.5
errors = tuple(k in (3, 25) for k in range(41))  # joint_velocity_violation, communication_constraints_violation
reflex = tuple(k == 6 for k in range(41))  # joint_reflex
state = FrankaRobotState(
    **values,
    errors=errors,
    reflex_reason=reflex,
    robot_mode=RobotMode.kReflex,
    controller_mode=StateControllerMode.kExternalController,
    motion_generator_mode=StateMotionGeneratorMode.kNone,
)
message_id = 123456789
packet = struct.pack("<Q", message_id) + state.pack_state()
assert len(packet) == 1377, len(packet)
(out / "state_v10.bin").write_bytes(packet)
expect = {
    "message_id": message_id,
    "q": values["q"], "q_d": values["q_d"], "dq": values["dq"], "tau_J": values["tau_J"],
    "tau_J_d": values["tau_J_d"], "dtau_J": values["dtau_J"],
    "tau_ext_hat_filtered": values["tau_ext_hat_filtered"], "theta": values["theta"],
    "dtheta": values["dtheta"], "O_T_EE": values["O_T_EE"],
    "control_command_success_rate": values["control_command_success_rate"],
    "errors": [k for k in range(41) if errors[k]], "reflex_reason": [k for k in range(41) if reflex[k]],
    "robot_mode": int(RobotMode.kReflex), "controller_mode": int(StateControllerMode.kExternalController),
    "motion_generator_mode": int(StateMotionGeneratorMode.kNone),
}
(out / "state_v10.json").write_text(json.dumps(expect, indent=1) + "\n")

tau = (1.5, -2.25, 3.0, -4.125, 0.5, -0.75, 0.0625)
command = UDPCommand.STRUCT.pack(987654321, *([0.0] * 7), *([0.0] * 7), *([0.0] * 16), *([0.0] * 6), *([0.0] * 2),
                                 False, True, *tau, True)
assert len(command) == 371
(out / "command_v10.bin").write_bytes(command)
(out / "command_v10.json").write_text(json.dumps({"message_id": 987654321, "tau_J_d": tau, "finished": True}) + "\n")
print("wrote", out)
