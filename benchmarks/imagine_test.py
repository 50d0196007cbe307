"""Goal imagination on the frozen test sets, against the goal-imagination issue's bars.

Usage::

    python -m benchmarks.imagine_test [--results benchmarks/results/imagine_test/results.json] [--note TEXT]

Reads the results of the last final reading (``fetch-tidy evaluate imagine --final ... --out
benchmarks/results/imagine_test``, logged in ``benchmarks/IMAGINE_TEST_LOG.md``); it runs no model
and reads no test set, so it can be rerun at will. It writes the bars per held-out axis, each rate
with its count and 95 % interval, into ``RESULTS.md``: object multisets never seen in training,
object counts outside the trained range (4-8), each style, the instance stage on true tidy masks,
the held-out style ``size``, and the latency.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from benchmarks.common import OUTPUT, RESULTS_MD, mark, measure_section, replace_section
from fetch_tidy.stats import Rate

RESULTS = OUTPUT / "imagine_test" / "results.json"
STYLES = ("rows", "columns", "in_place")
#: The held-out style: one the shipped arranger learned from a few hundred pairs (fine-tuning).
HELD_OUT_STYLE = "size"


def pooled(by_set: dict[str, Any], method: str, measure: str, **match: str) -> Rate | None:
    """``measure`` of ``method`` over the sets whose ``style``, ``multisets`` and ``objects`` are as in
    ``match``, as a count; None where it was not measured."""
    hits = n = 0
    for info in by_set.values():
        row = info["summary"].get(method)
        if any(info[k] != v for k, v in match.items()) or row is None or row.get(measure) is None:
            continue
        hits += round(row[measure] * row["scenes"])
        n += row["scenes"]
    return Rate(hits, n) if n else None


def bar_row(label: str, rate: Rate | None, bar: float) -> tuple[str, str, str]:
    """One ``measure | value | target`` row; a rate not measured misses its bar."""
    value = "not measured ✗" if rate is None else f"{rate.format(1)} {mark(rate.value >= bar)}"
    return label, value, f">= {100 * bar:g} %"


def rows_of(results: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The bars, measured: a set the shipped arranger was not run on (a style it never learned) is
    not measured, and misses its bar."""
    by_set = results["by_set"]
    cc = "count_consistency"
    rows = [
        bar_row(f"ours, unseen multisets, {s}", pooled(by_set, "ours", cc, style=s, multisets="unseen"), 0.97)
        for s in STYLES
    ]
    for o in ("1-3", "9-10"):
        rows += [
            bar_row(f"ours, {o} objects, {s}", pooled(by_set, "ours", cc, style=s, objects=o), 0.95) for s in STYLES
        ]
    rows += [
        bar_row(
            f"ours, style {s} (4-8 objects, seen and unseen multisets)",
            pooled(by_set, "ours", cc, style=s, objects="4-8"),
            0.98,
        )
        for s in STYLES
    ]
    rows += [
        bar_row(
            f"instance stage on true tidy masks, {s} (all counts)", pooled(by_set, "ground_truth", cc, style=s), 0.995
        )
        for s in (*STYLES, HELD_OUT_STYLE)
    ]
    h = HELD_OUT_STYLE
    rows += [
        bar_row(f"held-out style {h}: count consistency", pooled(by_set, "ours", cc, style=h), 0.90),
        bar_row(f"held-out style {h}: tidy by the rule-free judge", pooled(by_set, "ours", "goal_tidy", style=h), 0.90),
    ]
    lat = results["summary"]["ours"].get("latency_ms")
    if lat is not None:
        rows.append(("ours: latency per image, CPU", f"{lat:.0f} ms {mark(lat <= 100)}", "<= 100 ms"))
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", type=Path, default=RESULTS)
    p.add_argument("--note", default="", help="a sentence on how the reading went, printed under the table")
    args = p.parse_args()
    results = json.loads(args.results.read_text())
    if results["settings"].get("split") != "test":
        raise SystemExit(f"{args.results} is not a final reading (split {results['settings'].get('split')!r})")
    v = results["versions"]
    about = (
        f"Reading: `{results['command']}`, logged with its date, commit and the digests of the weights and "
        "test sets in `benchmarks/IMAGINE_TEST_LOG.md` (full tables there and in "
        "`benchmarks/results/imagine_test/results.md`).  \n"
        "Versions: " + ", ".join(f"{k} {v.get(k)}" for k in ("mujoco", "torch", "ompl", "mink")) + ". "
        "Rates with their counts and 95 % Wilson intervals; count consistency counts the imagined tidy mask "
        "with the learned instance stage."
    )
    body = measure_section(
        "Goal imagination on the frozen test sets (top camera, 128x96)",
        "python -m benchmarks.imagine_test",
        about,
        rows_of(results),
    )
    if args.note:
        body += f"\n{args.note}\n"
    replace_section(RESULTS_MD, "imagine-test", body)
    print(body)


if __name__ == "__main__":
    main()
