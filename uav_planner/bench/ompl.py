"""OMPL's RRTstar, InformedRRTstar and BITstar on our workspaces, for the side-by-side benchmark.

Needs the ``bench`` extra (``pip install -e ".[bench]"``). OMPL checks states and motions with the
same exact queries as our engine (a Python callback into the JIT-compiled kernels), plans with
range (step) 10 m and its own default rewiring (k-nearest), and minimises path length.

Termination: RRTstar and InformedRRTstar stop after the same number of iterations as ours (their
``numIterations``) or the same wall-clock budget. BITstar has no comparable iteration count in the
Python bindings, so it always runs on a wall-clock budget: the given one, or else 10 ms.
OMPL seeds its generator once per process (it refuses later reseeding), so its runs are not
reproducible one by one.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import UavPlannerError
from ..geometry import kernels
from ..geometry.workspace import Query, Workspace

OMPL_PLANNERS = ("ompl-RRTstar", "ompl-InformedRRTstar", "ompl-BITstar")
"""Names used in the benchmark's tables."""

BITSTAR_DEFAULT_BUDGET_S = 0.01
"""BIT*'s wall-clock budget when the benchmark has none, seconds."""


@dataclass(frozen=True)
class OmplRun:
    """One OMPL run: success, raw path (metres), its length, time and iterations."""

    success: bool
    path: NDArray[np.float64]
    length: float
    time_s: float
    iterations: int


def _ompl():  # type: ignore[no-untyped-def]
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        raise UavPlannerError(
            '--ompl needs OMPL: install the bench extra with pip install -e ".[bench]"'
        ) from None
    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    return ob, og


def run_ompl(
    name: str,
    ws: Workspace,
    query: Query,
    seed: int,
    iterations: int,
    time_budget_s: float | None,
) -> OmplRun:
    """Run one OMPL planner (a name of :data:`OMPL_PLANNERS`) for ``query`` on ``ws``.

    The search runs from ``query.start`` to ``query.goal``.
    """
    ob, og = _ompl()
    g = ws.grid
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    xmin, ymin, xmax, ymax = ws.bounds
    bounds.setLow(0, xmin)
    bounds.setLow(1, ymin)
    bounds.setHigh(0, xmax)
    bounds.setHigh(1, ymax)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: bool(kernels.point_free(g, s[0], s[1])))

    class ExactMotion(ob.MotionValidator):  # type: ignore[name-defined]
        def checkMotion(self, s1, s2, *rest):  # type: ignore[no-untyped-def]
            return bool(kernels.segment_free(g, s1[0], s1[1], s2[0], s2[1]))

    motion = ExactMotion(si)
    si.setMotionValidator(motion)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = float(query.start[0]), float(query.start[1])
    goal[0], goal[1] = float(query.goal[0]), float(query.goal[1])
    pdef.setStartAndGoalStates(start, goal, 1e-6)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = getattr(og, name.removeprefix("ompl-"))(si)
    if hasattr(planner, "setRange"):
        planner.setRange(10.0)
    planner.setProblemDefinition(pdef)
    planner.setup()
    if time_budget_s is not None:
        ptc = ob.timedPlannerTerminationCondition(time_budget_s)
    elif hasattr(planner, "numIterations"):
        ptc = ob.PlannerTerminationCondition(lambda: planner.numIterations() >= iterations)
    else:
        ptc = ob.timedPlannerTerminationCondition(BITSTAR_DEFAULT_BUDGET_S)
    t0 = time.perf_counter()
    planner.solve(ptc)
    dt = time.perf_counter() - t0
    its = int(planner.numIterations()) if hasattr(planner, "numIterations") else 0
    if not pdef.hasExactSolution():
        return OmplRun(False, np.zeros((0, 2)), math.nan, dt, its)
    sol = pdef.getSolutionPath()
    pts = np.array([[sol.getState(i)[0], sol.getState(i)[1]] for i in range(sol.getStateCount())])
    ok = not ws.path_violations(pts)
    return OmplRun(ok, pts, float(np.hypot(*np.diff(pts, axis=0).T).sum()), dt, its)
