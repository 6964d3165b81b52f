"""tdectl from Python: robot models, the controllers of time-delay estimation (AISMC, IMPC,
HIMPC, …) and their baselines, the sensor model, and the scenario runner.

One configuration serves the command line and Python: a controller is built from a scenario file
(:meth:`Controller.from_scenario`) or from a dict shaped like one (:func:`controller`), and steps
in the caller's own loop. See docs/python.md.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np

from ._native import Controller, Model, Sensors, __version__
from . import _native

__all__ = ["Controller", "Model", "Sensors", "controller", "drive", "run", "__version__"]


def controller(config: Mapping[str, Any], base: Optional[str] = None) -> Controller:
    """A controller from a dict shaped like a scenario file: ``robot`` (a built-in name or a URDF
    path, relative to ``base``), ``controller`` (the ``[controller]`` section: ``kind`` and its
    keys), and as needed ``tasks`` (the ``[[tasks]]`` list: their kinds, levels and gains;
    targets come with each step), ``limits``, ``lock``, ``sample_time``, ``initial_q``, ``sensors``.

    Errors are ``ValueError`` naming the key and the value, as ``tdectl run`` names them.
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"config: expected a dict, got {type(config).__name__}")
    return Controller.from_json(json.dumps(dict(config)), None if base is None else os.fspath(base))


def run(path: "os.PathLike[str] | str", set: Optional[Mapping[str, Any]] = None) -> Tuple[Dict[str, Any], Dict[str, np.ndarray]]:
    """Run a scenario file in tdectl's own simulator, writing nothing; the GIL is released while
    it runs. ``set``: overrides as ``tdectl run --set key=value`` takes them. Returns the summary
    (the ``summary.json`` a run writes) and the log, one numpy array per ``log.csv`` column."""
    summary, columns, data = _native.run(os.fspath(path), None if set is None else dict(set))
    return json.loads(summary), {c: data[:, i].copy() for i, c in enumerate(columns)}


def drive(
    path: "os.PathLike[str] | str",
    host: str,
    out: "os.PathLike[str] | str",
    set: Optional[Mapping[str, Any]] = None,
    **settings: Any,
) -> Dict[str, Any]:
    """Drive a scenario on a Franka robot (``tdectl drive PATH --franka HOST --out OUT``) over its
    network protocol, the GIL released (a simulator in this process, such as franky-sim, keeps
    running). ``settings``: ``plots``, ``state_timeout_ms``, ``start_tolerance``, ``rest_velocity``,
    ``torque_rate``, ``ramp_time``, ``max_missed_commands``, ``velocity`` ("robot" or
    "difference"), ``recover`` (docs/hardware.md). Returns the summary (``summary.json``, with its
    ``drive`` section); a run the robot or the watchdog ended has that status. Raises ValueError
    on bad input and RuntimeError when the connection fails or the start is refused."""
    return json.loads(_native.drive(os.fspath(path), host, os.fspath(out), None if set is None else dict(set), **settings))
