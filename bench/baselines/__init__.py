"""Baseline planners for the Table 4 comparison (issue 6), all behind one interface.

`PLANNERS` maps a name to `planner(start, goal, index, vehicle, params, budget_s)`, which returns
an (N, 3) array of samples or None. Each planner makes its own path flyable (our 3D Dubins
paths through its waypoints, or OMPL's Vana curves) and checks it against the envelopes; the
harness then judges every path with the same independent verifier (`common.judge`), and a path
that fails counts as a failure.
"""

from __future__ import annotations

from bench.baselines.apf import apf
from bench.baselines.common import Planner, judge
from bench.baselines.envelope import ours, paper, reference, tg3d
from bench.baselines.rrt import HAVE_OMPL, rrtconnect, rrtstar
from bench.baselines.sas import sas

PLANNERS: dict[str, Planner] = {
    "ours": ours,
    "paper": paper,
    "tg3d": tg3d,
    "sas": sas,
    "apf": apf,
    "rrtconnect": rrtconnect,
    "rrtstar": rrtstar,
    "reference": reference,
}

__all__ = ["HAVE_OMPL", "PLANNERS", "Planner", "judge"]
