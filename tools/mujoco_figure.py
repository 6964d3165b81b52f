#!/usr/bin/env python3
"""docs/img/mujoco-vs-tdectl.png: one run on tdectl's plant and on MuJoCo (docs/python-mujoco.md).

    PYTHONPATH=python target/pyvenv/bin/python tools/mujoco_figure.py   (matplotlib in the venv)

(a) Table 2.1 AISMC on planar3, joint-2 error (measured, as tdectl's summary counts it), first
10 s: tdectl's plant, MuJoCo with the same smooth Coulomb law, MuJoCo with its frictionloss.
(b) The FR3 HIMPC hierarchy, TCP position error norm: tdectl's plant (franky-sim's URDF) and
MuJoCo (franky-sim's MJCF, whose armature, damping and dry friction the controller does not know).
"""
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import tdectl
import tdectl.mujoco as tm

OUT = "docs/img/mujoco-vs-tdectl.png"


def main():
    fig, ax = plt.subplots(2, 1, figsize=(9, 7))
    sc = "scenarios/ch2/table2.1-aismc.toml"
    s, log = tdectl.run(sc, set={"duration": 10.0})
    ax[0].plot(log["t"], np.degrees(log["e1"]), lw=0.8, label="tdectl plant (RK4 of the ABA, smooth tanh friction)")
    for fr, style in (("smooth", "--"), ("frictionloss", ":")):
        r = tm.closed_loop(sc, duration=10.0, friction=fr)
        ax[0].plot(r["t"], np.degrees(r["error"][:, 1]), style, lw=0.8, label=f"MuJoCo RK4, friction {fr}")
    ax[0].set_xlabel("time t [s]")
    ax[0].set_ylabel("joint 2 error $q_d - q$ [deg]")
    ax[0].set_title("Table 2.1 AISMC, planar3")
    ax[0].legend(fontsize=8, loc="upper right")
    ax[0].grid(alpha=0.3)

    d = tempfile.mkdtemp()
    sc = tm.fr3_scenario("himpc-tasks", d, duration=10.0)
    s, log = tdectl.run(sc)
    e = np.sqrt(sum(log[f"tcp.{c}_err"] ** 2 for c in "xyz"))
    ax[1].plot(log["t"], 1e3 * e, lw=0.8, label="tdectl plant (franky-sim's URDF)")
    r = tm.closed_loop(sc, plant=tm.fr3_plant())
    ax[1].plot(r["t"], 1e3 * np.linalg.norm(r["error"][:, :3], axis=1), lw=0.8, label="MuJoCo (franky-sim's MJCF)")
    ax[1].set_xlabel("time t [s]")
    ax[1].set_ylabel("TCP position error $\\|x_d - x\\|$ [mm]")
    ax[1].set_title("FR3, HIMPC: TCP circle / orientation hold / joint-1 posture")
    ax[1].legend(fontsize=8, loc="upper right")
    ax[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT, dpi=120)
    print("wrote", OUT)


if __name__ == "__main__":
    main()
