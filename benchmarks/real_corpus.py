"""What the tool makes of real users' mission files: the corpus in tests/data/real/.

    python benchmarks/real_corpus.py [--corpus tests/data/real] [--planner shortest] [--csv OUT]

Each file is run twice:

- as a user would, through the CLI's ``main`` in-process: ``uav-planner validate FILE`` and
  ``uav-planner plan FILE --planner P --out OUT`` (with the file's own zones, if any). A
  traceback (an exception out of ``main``) is counted apart: it is a bug whatever the file;
- through :func:`uav_planner.bench.corpus.evaluate`: read, routed with nothing to avoid (it must
  come back unchanged), then routed around two square zones laid across its longest legs; the
  items lost (must be 0) and the closest approach of any leg to a zone (must keep the clearance)
  are measured independently of the planner.

Prints a Markdown summary per format folder, the median routing time, and the refusals.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import csv
import io
import math
import re
import statistics
import tempfile
from pathlib import Path

from uav_planner.bench.corpus import evaluate
from uav_planner.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]


def _run(argv: list[str]) -> tuple[int | str, str]:
    """Exit code (or ``"traceback"``) and the last stderr line of one CLI call."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc: int | str = cli(argv)
    except Exception as e:  # a bug: every failure must be a one-line error
        return "traceback", f"{type(e).__name__}: {e}"
    lines = err.getvalue().strip().splitlines()
    return rc, lines[-1] if lines else ""


def _reason(line: str) -> str:
    """The kind of a refusal: its message without the file name, numbers and quoted values."""
    text = line.split(": error: ", 1)[-1]
    text = re.sub(r"^\S+\.(plan|waypoints|txt|json|geojson|mission)\S*:?\s*", "", text)
    text = re.sub(r"'[^']*'|\"[^\"]*\"|-?\d+(\.\d+)?", "…", text)
    return " ".join(text.split()[:9])


def main() -> None:
    """Print the summary (and write one row per file with ``--csv``)."""
    from uav_planner.planning.planners import Planner

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=ROOT / "tests" / "data" / "real")
    ap.add_argument("--planner", default="shortest")
    ap.add_argument("--csv", type=Path)
    args = ap.parse_args()
    files = sorted(p for p in args.corpus.rglob("*") if p.is_file() and p.name != "SOURCES.md")
    planner = Planner(args.planner, seed=0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for f in files:
            rc_v, why_v = _run(["validate", str(f)])
            out = Path(tmp) / (f.stem + (".waypoints" if f.parent.name == "wpl" else ".plan"))
            rc_p, why_p = _run(["plan", str(f), "--planner", args.planner, "--out", str(out)])
            o = evaluate(f, planner)
            touching = o.status == "planned" and not (
                o.gap_m > 0 and (o.near or o.gap_m >= o.clearance_m - 0.02)
            )
            rows.append(
                {
                    "file": str(f.relative_to(args.corpus)),
                    "format": f.parent.name,
                    "validate": rc_v,
                    "plan": rc_p,
                    "status": o.status,
                    "items": o.items,
                    "zones": o.zones,
                    "rerouted": o.rerouted,
                    "surveys_replanned": o.replanned,
                    "lost": len(o.lost),
                    "gap_m": "" if math.isinf(o.gap_m) else round(o.gap_m, 3),
                    "touching": int(touching),
                    "seconds": round(o.seconds, 4),
                    "refusal": _reason(o.message or why_p or why_v)
                    if o.status in ("refused", "far")
                    else "",
                }
            )
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print(
        "| format | files | missions read | fence/rally files | refused | planned round zones "
        "| far | items | zones | legs rerouted | surveys replanned | items lost | legs touching "
        "| CLI tracebacks |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for fmt in sorted({r["format"] for r in rows}):
        sel = [r for r in rows if r["format"] == fmt]
        kinds = collections.Counter(r["status"] for r in sel)
        tb = sum("traceback" in (r["validate"], r["plan"]) for r in sel)
        print(
            f"| {fmt} | {len(sel)} | {kinds['planned'] + kinds['far']} "
            f"| {kinds['fence'] + kinds['rally']} | {kinds['refused']} | {kinds['planned']} "
            f"| {kinds['far']} "
            f"| {sum(int(r['items']) for r in sel)} | {sum(int(r['zones']) for r in sel)} "
            f"| {sum(int(r['rerouted']) for r in sel)} "
            f"| {sum(int(r['surveys_replanned']) for r in sel)} | {sum(int(r['lost']) for r in sel)} "
            f"| {sum(int(r['touching']) for r in sel)} | {tb} |"
        )
    planned = [float(r["seconds"]) for r in rows if r["status"] == "planned"]
    if planned:
        print(
            f"\nRouting round the zones ({args.planner}): median {statistics.median(planned):.3f} s, "
            f"max {max(planned):.2f} s over {len(planned)} missions"
        )
    print("\nRefusals (read and refused, or too far apart for zones):\n")
    refusals = collections.Counter(r["refusal"] for r in rows if r["refusal"])
    for reason, count in refusals.most_common():
        print(f"- {count} × {reason}")


if __name__ == "__main__":
    main()
