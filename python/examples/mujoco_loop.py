"""Close the loop of a tdectl controller on MuJoCo: Table 2.1's AISMC on planar3 for 5 s.

    target/pyvenv/bin/python python/examples/mujoco_loop.py   (from the repository root)

tdectl.mujoco.closed_loop does the same with every scenario setting honoured; this is its shape.
"""
import numpy as np
import tdectl
import tdectl.mujoco as tm

scenario = "scenarios/ch2/table2.1-aismc.toml"
ctrl = tdectl.Controller.from_scenario(scenario)                 # AISMC, the scenario's gains
sensors = tdectl.Sensors.from_scenario(scenario)                 # quantized encoders, differences
plant = tm.plant_from_urdf("robots/planar3.urdf", friction="smooth", timestep=ctrl.sample_time / 10)
plant.reset(ctrl.initial_q)
tau_prev, errors = np.zeros(ctrl.nv), []
for k in range(5000):                                            # 5 s at 1 kHz
    t = k * ctrl.sample_time
    q, v, a = sensors.measure(t, plant.q, tau_prev)              # what the encoders give
    tau = ctrl.step_scenario(t, q, v, a, tau_prev)               # the scenario's reference + TDE
    plant.step(tau, substeps=10)                                 # held 1 ms, 10 RK4 sub-steps
    tau_prev = plant.applied_torque.copy()
    errors.append(ctrl.reference(t)["q"] - q)
print("RMS joint error, deg:", np.degrees(np.sqrt(np.mean(np.square(errors), axis=0))))
