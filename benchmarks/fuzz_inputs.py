"""Fuzz sweep of the mission readers, outside CI.

Seeded hostile inputs go through ``validate`` and ``plan`` in one process, which counts clean
errors, valid plans, crashes and hangs.

    python benchmarks/fuzz_inputs.py [--seed 15] [--inputs 2000] [--limit 20] [--keep DIR]

The inputs are mutations of the bundled ``missions/*.plan`` and ``missions/bench/*.json``, of
GeoJSON and QGC WPL files written from them, and random bytes: numeric extremes, type swaps, deep
nesting, huge strings, lone surrogates and terminal escapes, missing and extra keys, degenerate,
self-intersecting and duplicated-vertex polygons, NaN and Infinity as numbers and as strings,
truncated files. Each input (one to three mutations) is written to a file and run as
``validate FILE`` and ``plan FILE --iterations 200 --planner P`` through :func:`uav_planner.cli.main`
(``.waypoints`` files also as ``upload FILE`` towards a port nobody listens on), each run with a
time limit. P is RRT* or informed RRT* for most inputs and one of the neural planners for one in
ten, as those cost about a second per plan on two cores.

Counts: a clean error exits 2 with one line on stderr; a valid plan exits 0, or 1 for no path
found (for ``upload``: no vehicle answered); a crash is an exception out of ``main`` or a
traceback on stderr (or any other outcome); a hang is a run over the limit. Exit status 1 if
there was any crash or hang; each is listed with its input file (kept with ``--keep``).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import logging
import math
import random
import sys
import tempfile
import time
import traceback
import unicodedata
import warnings
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from time_limit import Hung, time_limit

from uav_planner.cli import main
from uav_planner.io import load_mission, write_geojson
from uav_planner.io.qgc_plan import read_plan_items
from uav_planner.io.wpl import wpl_text

ROOT = Path(__file__).resolve().parents[1]
UPLOAD = ["--connection", "udpout:127.0.0.1:9", "--timeout", "0.2"]
PLANNERS = (
    ["rrt-star"] * 9
    + ["informed-rrt-star"] * 9
    + [
        "neural-rrt-star",
        "neural-informed-rrt-star",
    ]
)
TERMINAL = ["\x1b[2J", "\x1b[31m", "\n", "\r", "\x00", "\x07", "\x9b", "\u202e", "\u2028"]
SURROGATES = ["\ud800", "\udbff", "\udc00", "\udfff"]


# --- seeds -----------------------------------------------------------------------------------


def seeds() -> list[tuple[str, Any]]:
    """``(extension, document)``: the bundled plans and maps, and GeoJSON and WPL from them."""
    out: list[tuple[str, Any]] = []
    plans = sorted((ROOT / "missions").glob("*.plan"))
    for path in plans + sorted((ROOT / "missions" / "bench").glob("*.json")):
        out.append((path.suffix[1:], json.loads(path.read_text())))
    with tempfile.TemporaryDirectory() as tmp:
        for path in plans:
            mission = load_mission(path)
            geo = Path(tmp) / f"{path.stem}.geojson"
            write_geojson(geo, mission, [[*mission.home, mission.altitude_m]])
            out.append(("geojson", json.loads(geo.read_text())))
            # The bundled plans hold a start and goal: read their items, do not send them.
            items, fence, rally = read_plan_items(path, check_mission=False)
            for its in (items, fence, rally):
                if its:
                    out.append(("waypoints", wpl_text(its)))
    return out


# --- mutations of JSON documents -------------------------------------------------------------

Slot = tuple[Any, Any]  # (container, key or index)


def _slots(doc: Any) -> list[Slot]:
    """Every (container, key) in the document (iteratively)."""
    out: list[Slot] = []
    stack = [doc]
    while stack:
        node = stack.pop()
        keys = list(node) if isinstance(node, dict) else range(len(node))
        for k in keys:
            out.append((node, k))
            if isinstance(node[k], dict | list):
                stack.append(node[k])
    return out


def _rings(doc: Any) -> list[list[Any]]:
    """Lists of at least three coordinate pairs (polygon rings)."""
    return [
        c[k]
        for c, k in _slots(doc)
        if isinstance(c[k], list)
        and len(c[k]) >= 3
        and all(isinstance(p, list) and len(p) >= 2 for p in c[k])
        and all(isinstance(v, int | float) for p in c[k] for v in p[:2])
    ]


class Raw:
    """Text put into the JSON verbatim (integers Python cannot print, nesting json cannot)."""

    counter = 0

    def __init__(self, text: str) -> None:
        Raw.counter += 1
        self.text = text
        self.mark = f"@@RAW{Raw.counter}@@"


def _extreme(rng: random.Random) -> Any:
    return rng.choice(
        [
            0,
            -0.0,
            1e308,
            -1e308,
            1e300,
            -1e300,
            5e-324,
            2**31,
            -(2**31) - 1,
            2**63,
            2**64 + 1,
            65_536,
            3.5e38,
            -3.5e38,
            1e39,
            1e9,
            -1e9,
            math.nan,
            math.inf,
            -math.inf,
            Raw("9" * rng.randint(309, 4300)),
            Raw("-" + "1" * rng.randint(4301, 20_000)),
            Raw("1" * rng.randint(19, 308)),
            Raw("1e400"),
            Raw("-1e-400"),
        ]
    )


def _weird_string(rng: random.Random) -> str:
    parts = [*TERMINAL, *SURROGATES, "x", "é", "𝔘", " ", "\\", '"', "%s", "{}", "NaN"]
    return "".join(rng.choice(parts) for _ in range(rng.randint(1, 30)))


def _swap(rng: random.Random) -> Any:
    return rng.choice(
        [
            None,
            True,
            False,
            "x",
            "",
            [],
            {},
            [1, 2],
            [[1, 2]],
            {"a": 1},
            "NaN",
            "Infinity",
            "-Infinity",
            "1e999",
            "30",
            _weird_string(rng),
        ]
    )


def _deep(rng: random.Random) -> Any:
    depth = rng.choice([rng.randint(10, 40), rng.randint(900, 1100), rng.randint(2000, 50_000)])
    if rng.random() < 0.5:
        return Raw("[" * depth + "]" * depth)
    return Raw('{"a":' * depth + "1" + "}" * depth)


def _mutate_value(rng: random.Random, doc: Any, kind: str, place: Callable[[Any], Any]) -> bool:
    """Apply a value mutation of ``kind`` somewhere in ``doc``; False if it has nowhere to go."""
    slots = _slots(doc)
    numeric = [(c, k) for c, k in slots if isinstance(c[k], int | float)]
    strings = [(c, k) for c, k in slots if isinstance(c[k], str)]
    dicts = [c for c, _ in slots if isinstance(c, dict)] or [doc]
    if kind in ("extreme", "nan") and numeric:
        c, k = rng.choice(numeric)
        c[k] = place(
            _extreme(rng)
            if kind == "extreme"
            else rng.choice([math.nan, math.inf, -math.inf, "NaN", "nan", "Infinity", "inf"])
        )
    elif kind == "swap" and slots:
        c, k = rng.choice(slots)
        c[k] = _swap(rng)
    elif kind == "deep" and slots:
        c, k = rng.choice(slots)
        c[k] = place(_deep(rng))
    elif kind == "string":
        if strings:
            c, k = rng.choice(strings)
            c[k] = _weird_string(rng)
        elif isinstance(doc, dict):
            doc["name"] = _weird_string(rng)
    elif kind == "huge":
        target = rng.choice(strings) if strings else None
        text = rng.choice(["A", "\x1b", "\ud800", "é"]) * rng.choice([300, 10**5, 10**6])
        if target:
            target[0][target[1]] = text
        elif isinstance(doc, dict):
            doc["name"] = text
    elif kind == "missing":
        d = rng.choice(dicts)
        if d:
            del d[rng.choice(list(d))]
    elif kind == "extra":
        d = rng.choice(dicts)
        d[rng.choice(["extra", "type", "frame", "fileType", "role", _weird_string(rng)])] = _swap(
            rng
        )
    else:
        return False
    return True


def _mutate_ring(rng: random.Random, ring: list[Any], kind: str) -> None:
    """Make ``ring`` degenerate, self-crossing, or (any other kind) repeat some of its vertices."""
    if kind == "degenerate":
        choice = rng.randrange(4)
        if choice == 0:
            del ring[rng.randint(0, 2) :]
        elif choice == 1:
            ring[:] = [copy.deepcopy(ring[0]) for _ in ring]
        elif choice == 2:  # collinear
            a, b = ring[0], ring[1]
            ring[:] = [[a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])] for t in
                       (0, 0.5, 1, 2, 3)]  # fmt: skip
        else:  # a sliver
            ring[2] = [ring[0][0] + 1e-12, ring[0][1]]
    elif kind == "crossing":
        i, j = rng.sample(range(len(ring)), 2)
        ring[i], ring[j] = ring[j], ring[i]
    else:
        for _ in range(rng.randint(1, 5)):
            i = rng.randrange(len(ring))
            ring.insert(i, copy.deepcopy(ring[i]))


def _mutate_json(rng: random.Random, doc: Any) -> str:
    """One to three mutations of a parsed JSON document, serialised (raw text spliced in)."""
    raws: list[Raw] = []

    def place(value: Any) -> Any:
        if isinstance(value, Raw):
            raws.append(value)
            return value.mark
        return value

    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        rings = _rings(doc)
        kind = rng.choice(
            ["extreme", "extreme", "swap", "deep", "string", "missing", "extra", "nan",
             "degenerate", "crossing", "duplicate", "huge"]
        )  # fmt: skip
        if not _mutate_value(rng, doc, kind, place) and rings:
            _mutate_ring(rng, rng.choice(rings), kind)
    text = json.dumps(doc, indent=rng.choice([None, 1]))
    for raw in raws:
        text = text.replace(f'"{raw.mark}"', raw.text)
    return text


# --- mutations of WPL text and of bytes ------------------------------------------------------


def _mutate_wpl(rng: random.Random, text: str) -> str:
    lines = text.splitlines()
    for _ in range(rng.choice([1, 1, 2])):
        n = rng.randrange(1, len(lines)) if len(lines) > 1 else 0
        cols = lines[n].split("\t")
        choice = rng.randrange(6)
        if choice == 0 and len(cols) == 12:
            value = _extreme(rng)
            cols[rng.randrange(12)] = value.text if isinstance(value, Raw) else str(value)
        elif choice == 1 and len(cols) == 12:
            cols[rng.randrange(12)] = rng.choice(
                ["nan", "inf", "-inf", "x", "", "300", "65536", "1e39", _weird_string(rng)]
            )
        elif choice == 2:
            cols = cols[: rng.randrange(len(cols) + 1)] + ["0"] * rng.randint(0, 3)
        elif choice == 3:
            lines.insert(n, lines[n])  # a duplicated item: out of sequence
        elif choice == 4:
            lines[0] = rng.choice(["QGC WPL 120", "", "QGC WPL 110 x", _weird_string(rng)])
        else:
            lines += lines[1:] * rng.choice([1, 10, 70_000 // max(1, len(lines))])
        if choice in (0, 1, 2):
            lines[n] = "\t".join(cols)
    return "\n".join(lines) + "\n"


def _bytes(rng: random.Random, data: bytes) -> bytes:
    choice = rng.randrange(3)
    if choice == 0:  # truncated
        return data[: rng.randrange(len(data) + 1)]
    if choice == 1:  # random bytes spliced in
        i = rng.randrange(len(data) + 1)
        return data[:i] + rng.randbytes(rng.randint(1, 64)) + data[i:]
    return rng.randbytes(rng.choice([1, 100, 10_000]))  # random bytes


def inputs(seed: int, count: int) -> Iterator[tuple[str, bytes]]:
    """``count`` hostile inputs ``(extension, content)``, the same for the same seed."""
    rng = random.Random(seed)
    base = seeds()
    for _ in range(count):
        ext, doc = rng.choice(base)
        doc = copy.deepcopy(doc)
        roll = rng.random()
        if ext == "waypoints":
            data = _mutate_wpl(rng, doc).encode("utf-8", "surrogatepass")
        else:
            data = _mutate_json(rng, doc).encode("utf-8", "surrogatepass")
        if roll < 0.12:
            data = _bytes(rng, data)
        if rng.random() < 0.03:
            ext = rng.choice(["plan", "json", "geojson", "waypoints", "txt"])
        yield ext, data


# --- running ---------------------------------------------------------------------------------


def has_raw(text: str) -> bool:
    """Whether ``text`` holds a character a terminal acts on (other than a newline)."""
    return any(
        c != "\n" and unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp", "Cs") for c in text
    )


def run(argv: list[str], limit_s: float, outputs: Sequence[Path] = ()) -> tuple[str, str]:
    """``(outcome, detail)`` of one CLI run: clean, valid, crash, hang, raw or left.

    "raw": a character a terminal acts on in the output; "left": an ``outputs`` file that a failed
    run left behind.
    """
    out, err = io.StringIO(), io.StringIO()
    try:
        with (
            time_limit(limit_s),
            contextlib.redirect_stdout(out),
            contextlib.redirect_stderr(err),
            warnings.catch_warnings(),
        ):
            warnings.simplefilter("error")  # as the tests do: a warning is a crash
            rc = main(argv)
    except Hung:
        return "hang", f"over {limit_s} s"
    except BaseException:  # any escape from main() is what is counted
        return "crash", traceback.format_exc(limit=-3)
    text = err.getvalue()
    lines = text.strip().splitlines()
    if "Traceback" in text:
        return "crash", text[-2000:]
    if has_raw(out.getvalue()) or has_raw(text):
        return "raw", ascii((out.getvalue() + text)[:300])
    if rc != 0 and (left := [str(p) for p in outputs if p.exists()]):
        return "left", f"exit {rc} left {left}"
    if rc == 2 and len(lines) == 1:
        return "clean", lines[0][:200]
    if rc in (0, 1):
        return "valid", f"exit {rc}"
    return "crash", f"exit {rc}, stderr {text[:500]!r}"


def sweep(seed: int, count: int, limit_s: float, keep: Path | None) -> Counter[str]:
    """Run every input; print each crash and hang; return the counts."""
    rng = random.Random(seed + 1)
    counts: Counter[str] = Counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for n, (ext, data) in enumerate(inputs(seed, count)):
            path = folder / f"input_{n:05d}.{ext}"
            path.write_bytes(data)
            planner = rng.choice(PLANNERS)
            runs = [
                ["validate", str(path)],
                ["plan", str(path), "--iterations", "200", "--planner", planner],
            ]
            if ext in ("waypoints", "txt"):
                runs.append(["upload", str(path), *UPLOAD])
            outcomes = []
            for argv in runs:
                outcome, detail = run(argv, limit_s)
                counts[f"{argv[0]}:{outcome}"] += 1
                outcomes.append(outcome)
                if outcome in ("crash", "hang"):
                    print(f"{outcome.upper()} {' '.join(argv)}\n{detail}", file=sys.stderr)
            worst = next((o for o in ("hang", "crash", "valid", "clean") if o in outcomes), "clean")
            counts["inputs"] += 1
            counts[worst] += 1
            if keep is None or worst not in ("crash", "hang"):
                path.unlink()
    return counts


def _quiet_logging() -> None:
    # The readers' warnings (a skipped ComplexItem) are not errors; keep them off the count.
    logging.basicConfig(handlers=[logging.NullHandler()], force=True)


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=15)
    parser.add_argument("--inputs", type=int, default=2000, help="how many inputs")
    parser.add_argument("--limit", type=float, default=20.0, help="seconds per run")
    parser.add_argument("--keep", type=Path, help="keep the inputs that crash or hang here")
    args = parser.parse_args(argv)
    _quiet_logging()
    warm: Callable[[], int] = lambda: main(  # noqa: E731 - compile the kernels outside the limit
        ["plan", str(ROOT / "missions" / "default.plan"), "--iterations", "20"]
    )
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        warm()
    t0 = time.monotonic()
    counts = sweep(args.seed, args.inputs, args.limit, args.keep)
    print(
        f"seed {args.seed}: {counts['inputs']} inputs in {time.monotonic() - t0:.0f} s: "
        f"{counts['clean']} clean errors, {counts['valid']} valid, "
        f"{counts['crash']} crashes, {counts['hang']} hangs"
    )
    print("runs: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()) if ":" in k))
    return 1 if counts["crash"] or counts["hang"] else 0


if __name__ == "__main__":
    sys.exit(_main())
