"""The paper's benchmark: every planner on every map, several seeded runs, exact optima.

``uav-planner bench`` runs each registered planner (and, with the ``bench`` extra, OMPL's RRTstar,
InformedRRTstar and BITstar) ``runs`` times on each local map of a directory, and writes:

- ``runs.csv``: one row per run, with :data:`CSV_COLUMNS` first;
- ``tables.md``: the paper's per-map table (mean ± std) and a summary per category;
- ``<map>.png``: each map with the first successful path of every planner.
"""

from __future__ import annotations

import contextlib
import csv
import io
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import MissionFileError, PlanningError
from ..geometry.workspace import Query, Workspace
from ..io import load_mission
from ..io.atomic import write_text
from ..mission import Mission
from ..planning.metrics import ompl_smoothness, smoothness_rad
from ..planning.planners import Planner, PlannerOptions, list_planners
from ..planning.result import PlanResult
from ..planning.shortest import shortest_path
from ..shipped import shipped_path

if TYPE_CHECKING:
    from .ompl import OmplRun

log = logging.getLogger(__name__)

CSV_COLUMNS = [
    "map",
    "category",
    "planner",
    "run",
    "seed",
    "success",
    "path_length",
    "optimum_length",
    "planning_time_s",
    "smoothness_rad",
    "iterations",
    "time_to_first_s",
]
"""The first columns of ``runs.csv``, in order."""

EXTRA_COLUMNS = [
    "length_ratio",
    "ompl_smoothness",
    "smoothed_length",
    "smoothed_smoothness_rad",
    "inference_time_s",
    "budget",
    "success_with_floor",
]
"""Further columns of ``runs.csv``."""

DEFAULT_MAPS = shipped_path("missions", "bench")
"""The 15 benchmark maps (package data; the checkout's in a source tree)."""


@dataclass(frozen=True)
class BenchMap:
    """One benchmark map.

    Attributes
    ----------
    name
        File stem.
    category
        The file's ``category`` key, else its name before the first ``_``.
    mission
        The map as a mission.
    workspace
        Its geometry.
    query
        Its start and goal, metres.
    optimum_m
        Exact shortest path length in the route checker's free space (the clearance kept), metres
        (:func:`~uav_planner.planning.shortest.shortest_path`; ``inf`` if the goal is unreachable).
    optimal_path
        ``(k, 2)`` the shortest path, metres.
    floor_solved
        Whether the exact planner answers the query in the planners' free space (the clearance
        and the planning margin): the floor a sampling run that fails falls back on outside the
        benchmark (:attr:`~uav_planner.planning.planners.PlannerOptions.exact_floor`).
    """

    name: str
    category: str
    mission: Mission
    workspace: Workspace
    query: Query
    optimum_m: float
    optimal_path: np.ndarray = field(repr=False)
    floor_solved: bool = True


@dataclass(frozen=True)
class BenchConfig:
    """What to run.

    Attributes
    ----------
    maps_dir
        Directory of local-map JSON files.
    out_dir
        Where results go.
    planners
        Planner names (``None``: every registered one).
    runs
        Runs per planner per map.
    iterations
        Iterations per run.
    time_budget_s
        If set, every planner (OMPL's too) runs a second time on this wall-clock budget per run,
        seconds, in the same benchmark; those rows are named ``planner@<ms>ms``.
    ompl
        Add OMPL's planners (needs the ``bench`` extra).
    progress
        Show a progress bar on stderr.
    record_dir
        Write a rerun recording of run 0 of every planner on every map here.
    weights
        A weights file (from ``uav-planner train``) for the neural planners instead of the
        shipped model.
    """

    maps_dir: Path = DEFAULT_MAPS
    out_dir: Path = Path("bench-out")
    planners: Sequence[str] | None = None
    runs: int = 10
    iterations: int = 1000
    time_budget_s: float | None = None
    ompl: bool = False
    progress: bool = True
    record_dir: Path | None = None
    weights: Path | None = None


def load_maps(maps_dir: Path) -> list[BenchMap]:
    """Read every ``*.json`` local map of ``maps_dir`` and compute its optimum (the exact planner).

    Raises
    ------
    MissionFileError
        The folder is missing or holds no map, or a map is invalid.
    """
    files = sorted(Path(maps_dir).glob("*.json")) if Path(maps_dir).is_dir() else []
    if not files:
        raise MissionFileError(
            maps_dir, "", "no *.json maps in this folder", "give --maps DIR with local-map files"
        )
    out = []
    for f in files:
        mission = load_mission(f)
        ws = Workspace.from_mission(mission)
        query = ws.mission_query(mission)
        opt, path = shortest_path(ws, query, margin=False)
        floor = math.isfinite(shortest_path(ws, query)[0])
        category = mission.category or f.stem.split("_")[0]
        out.append(BenchMap(f.stem, category, mission, ws, query, opt, path, floor))
    return out


def _row(
    m: BenchMap,
    planner: str,
    run: int,
    seed: int,
    success: bool,
    length: float,
    time_s: float,
    smooth: float,
    iterations: int,
    t_first: float,
    *,
    ompl_s: float,
    smoothed_len: float,
    smoothed_s: float,
    inference_s: float,
    budget: str,
    floor: bool,
) -> dict[str, Any]:
    return {
        "map": m.name,
        "category": m.category,
        "planner": planner,
        "run": run,
        "seed": seed,
        "success": int(success),
        "path_length": length if success else math.nan,
        "optimum_length": m.optimum_m,
        "planning_time_s": time_s,
        "smoothness_rad": smooth if success else math.nan,
        "iterations": iterations,
        "time_to_first_s": t_first,
        "length_ratio": length / m.optimum_m if success else math.nan,
        "ompl_smoothness": ompl_s if success else math.nan,
        "smoothed_length": smoothed_len if success else math.nan,
        "smoothed_smoothness_rad": smoothed_s if success else math.nan,
        "inference_time_s": inference_s,
        "budget": budget,
        "success_with_floor": int(success or floor),
    }


@dataclass(frozen=True)
class BenchResult:
    """What a benchmark produced.

    Attributes
    ----------
    maps
        The maps, with their optima.
    rows
        One dict per run, keyed by :data:`CSV_COLUMNS` and :data:`EXTRA_COLUMNS`.
    paths
        The first successful raw path per ``(map, planner)``, metres.
    curves
        Best cost / optimum after every iteration, ``(runs, iterations)`` per ``(map, planner)``
        (our planners only).
    """

    maps: list[BenchMap]
    rows: list[dict[str, Any]]
    paths: dict[tuple[str, str], np.ndarray]
    curves: dict[tuple[str, str], np.ndarray]


def run_bench(config: BenchConfig) -> BenchResult:
    """Run the benchmark.

    Raises
    ------
    PlanningError
        An unknown planner name.
    MissionFileError
        A bad maps folder.
    """
    from tqdm import tqdm

    known = list_planners()
    names = list(config.planners) if config.planners else known
    unknown = [n for n in names if n not in known]
    if unknown:
        raise PlanningError(
            f"unknown planner(s) {', '.join(unknown)}; choose from {', '.join(known)}"
        )
    maps = load_maps(config.maps_dir)
    passes = _passes(config)
    ompl_names: list[str] = []
    if config.ompl:
        from .ompl import OMPL_PLANNERS, run_ompl

        ompl_names = list(OMPL_PLANNERS)
    total = len(maps) * (len(names) + len(ompl_names)) * config.runs * len(passes)
    rows: list[dict[str, Any]] = []
    paths: dict[tuple[str, str], np.ndarray] = {}
    curves: dict[tuple[str, str], np.ndarray] = {}
    model = None  # the heatmap model, loaded by the first neural planner and shared after
    with tqdm(total=total, desc="bench", unit="run", disable=not config.progress) as bar:
        for suffix, iterations, budget_s in passes:
            budget = "time" if budget_s is not None else "iterations"
            # The paper's protocol: the search's own success, with no exact floor behind it (the
            # floor's success is the column success_with_floor), and a budget that bounds the
            # set-up and the search as OMPL's bounds its solve(), not the smoothing after it.
            options = PlannerOptions(
                iterations=iterations,
                time_budget_s=budget_s,
                exact_floor=False,
                budget_covers_finish=False,
            )
            planners = []
            for n in names:
                planners.append(Planner(n, options, model=model, weights=config.weights))
                model = model or planners[-1].model
            for mi, m in enumerate(maps):
                for planner in planners:
                    label = planner.name + suffix
                    curve = np.full((config.runs, iterations), np.inf)
                    for run in range(config.runs):
                        seed = 1000 * mi + run
                        record = None
                        if config.record_dir is not None and run == 0:
                            record = Path(config.record_dir) / f"{m.name}_{label}.rrd"
                        r = _plan(planner, m, seed, record)
                        _hold_curve(curve[run], r.search.best_cost / m.optimum_m)
                        rows.append(_planner_row(m, label, run, seed, r, budget))
                        if r.success:
                            paths.setdefault((m.name, label), r.raw_path)
                        bar.update()
                    if budget_s is None:
                        curves[(m.name, label)] = curve
                for name in ompl_names:
                    for run in range(config.runs):
                        seed = 1000 * mi + run
                        o = run_ompl(name, m.workspace, m.query, seed, iterations, budget_s)
                        rows.append(_ompl_row(m, name + suffix, run, seed, o, budget))
                        if o.success:
                            paths.setdefault((m.name, name + suffix), o.path)
                        bar.update()
    return BenchResult(maps, rows, paths, curves)


def _passes(config: BenchConfig) -> list[tuple[str, int, float | None]]:
    """The benchmark's passes as ``(label suffix, iterations, time budget in s or None)``.

    The paper's protocol (iterations), then, with a budget, everything again on that budget.
    """
    passes: list[tuple[str, int, float | None]] = [("", config.iterations, None)]
    if config.time_budget_s is not None:
        cap = max(config.iterations, int(config.time_budget_s * 1e6))  # never the limit
        passes.append((f"@{1000 * config.time_budget_s:g}ms", cap, config.time_budget_s))
    return passes


def _plan(planner: Planner, m: BenchMap, seed: int, record: Path | None) -> PlanResult:
    """One run of ``planner`` on ``m`` with generator seed ``seed``, recorded to ``record``."""
    recorder = None
    if record is not None:
        from ..viz.record import RerunRecorder

        recorder = RerunRecorder(record, planner.name)
    # A run that raises leaves no recording, not even a temporary file.
    with recorder or contextlib.nullcontext():
        r = planner.plan(
            m.workspace,
            start=m.query.start,
            goal=m.query.goal,
            rng=np.random.default_rng(seed),
            observer=recorder,
        )
    if recorder is not None:
        recorder.finish(r)
    return r


def _hold_curve(row: np.ndarray, best: np.ndarray) -> None:
    """Write a run's best cost / optimum per iteration into ``row``, holding the last value.

    A run that stopped early (or at a time budget) keeps its last value to the row's end.
    """
    row[: len(best)] = best
    if len(best) and len(best) < len(row):  # stopped early: hold the last
        row[len(best) :] = best[-1]


def _planner_row(
    m: BenchMap, label: str, run: int, seed: int, r: PlanResult, budget: str
) -> dict[str, Any]:
    """The CSV row of one run of our planners (``label`` with its pass's suffix)."""
    return _row(
        m,
        label,
        run,
        seed,
        r.success,
        r.raw.length_m,
        r.planning_time_s,
        r.raw.smoothness_rad,
        r.search.iterations,
        r.search.time_to_first_s,
        ompl_s=r.raw.ompl_smoothness,
        smoothed_len=r.smoothed.length_m,
        smoothed_s=r.smoothed.smoothness_rad,
        inference_s=r.inference_time_s,
        budget=budget,
        floor=m.floor_solved,
    )


def _ompl_row(
    m: BenchMap, label: str, run: int, seed: int, o: OmplRun, budget: str
) -> dict[str, Any]:
    """The CSV row of one OMPL run (no smoothing, no inference, no time to the first path)."""
    return _row(
        m,
        label,
        run,
        seed,
        o.success,
        o.length,
        o.time_s,
        smoothness_rad(o.path),
        o.iterations,
        math.nan,
        ompl_s=ompl_smoothness(o.path),
        smoothed_len=math.nan,
        smoothed_s=math.nan,
        inference_s=0.0,
        budget=budget,
        floor=False,  # OMPL's planners have none
    )


def _fmt(values: np.ndarray, scale: float = 1.0, digits: int = 1) -> str:
    v = values[np.isfinite(values)] * scale
    if len(v) == 0:
        return "–"
    return f"{v.mean():.{digits}f} ± {v.std():.{digits}f}"


def _median(v: np.ndarray, scale: float = 1.0, d: int = 1) -> str:
    f = v[np.isfinite(v)]
    return f"{np.median(f) * scale:.{d}f}" if len(f) else "–"


def category_table(rows: list[dict[str, Any]]) -> str:
    """The per-category summary (medians over maps × runs) as a Markdown table.

    Parameters
    ----------
    rows
        Benchmark rows as in ``runs.csv``.

    Returns
    -------
    str
        The header, the separator and one line per category and planner, each ending in a
        newline: length / optimum, path length (m), time (ms), smoothness (rad), success (%:
        the search's own, the paper's), and success with the exact floor behind it (%).
    """
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    out = io.StringIO()
    out.write(
        "| category | planner | length / optimum | path length (m) | time (ms) | smoothness (rad) "
        "| success | with exact floor |\n"
    )
    out.write("|---|---|---|---|---|---|---|---|\n")
    for c in dict.fromkeys(r["category"] for r in rows):
        for p in planners:
            sel = [r for r in rows if r["category"] == c and r["planner"] == p]
            if not sel:
                continue
            col = {
                k: np.array([r[k] for r in sel], dtype=float)
                for k in ("length_ratio", "path_length", "planning_time_s", "smoothness_rad")
            }
            ok = np.array([r["success"] for r in sel], dtype=float)
            floor = np.array([r["success_with_floor"] for r in sel], dtype=float)
            out.write(
                f"| {c} | {p} | {_median(col['length_ratio'], 1, 3)} | "
                f"{_median(col['path_length'])} | {_median(col['planning_time_s'], 1e3, 2)} | "
                f"{_median(col['smoothness_rad'], 1, 2)} | {100 * ok.mean():.0f} % | "
                f"{100 * floor.mean():.0f} % |\n"
            )
    return out.getvalue()


def tables(rows: list[dict[str, Any]]) -> str:
    """The paper's per-map table and the per-category summary, as Markdown."""
    maps = list(dict.fromkeys(r["map"] for r in rows))
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    out = io.StringIO()
    out.write(
        "# Benchmark\n\n## Per map (mean ± std over runs; length and smoothness before smoothing)\n\n"
    )
    out.write(
        "| map | planner | path length (m) | optimum (m) | time (ms) | smoothness (rad) | success |\n"
    )
    out.write("|---|---|---|---|---|---|---|\n")
    for m in maps:
        for p in planners:
            sel = [r for r in rows if r["map"] == m and r["planner"] == p]
            if not sel:
                continue
            col = {
                k: np.array([r[k] for r in sel], dtype=float)
                for k in ("path_length", "planning_time_s", "smoothness_rad", "success")
            }
            out.write(
                f"| {m} | {p} | {_fmt(col['path_length'])} | {sel[0]['optimum_length']:.1f} | "
                f"{_fmt(col['planning_time_s'], 1e3, 2)} | {_fmt(col['smoothness_rad'], 1, 2)} | "
                f"{100 * col['success'].mean():.0f} % |\n"
            )
    out.write("\n## Per category (medians over maps × runs)\n\n")
    out.write(category_table(rows))
    return out.getvalue()


def write_outputs(out_dir: Path, result: BenchResult) -> None:
    """Write ``runs.csv``, ``tables.md``, one PNG per map, one per category and convergence curves."""
    from ..viz.plot import plot_category, plot_convergence, plot_paths

    out = Path(out_dir)
    rows = result.rows
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS + EXTRA_COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_text(out / "runs.csv", buf.getvalue())
    write_text(out / "tables.md", tables(rows))
    for m in result.maps:
        named = {p: path for (mn, p), path in result.paths.items() if mn == m.name}
        named["optimum"] = m.optimal_path
        plot_paths(
            m.workspace, m.query, named, out / f"{m.name}.png", title=f"{m.name} ({m.category})"
        )
    for category in dict.fromkeys(m.category for m in result.maps):
        members = [m for m in result.maps if m.category == category]
        plot_category(
            [
                (
                    m.name,
                    m.workspace,
                    m.query,
                    {p: path for (mn, p), path in result.paths.items() if mn == m.name},
                )
                for m in members
            ],
            out / f"category_{category}.png",
            title=f"{category} maps",
        )
        planners = list(dict.fromkeys(p for (_, p) in result.curves))
        stacked = {
            p: np.concatenate(
                [result.curves[(m.name, p)] for m in members if (m.name, p) in result.curves]
            )
            for p in planners
        }
        plot_convergence(
            stacked,
            out / f"convergence_{category}.png",
            optimum_m=1.0,
            title=f"{category} maps: best cost over iterations (median, IQR)",
            ylabel="best path length / optimum",
        )
