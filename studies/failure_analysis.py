"""Failure analysis of a benchmark run on the ``dev`` suite: every failure by cause, object and situation.

Usage::

    python -m studies.failure_analysis --run out/dev_oracle --out docs/studies/failures/dev_oracle \
        [--replay] [--sheets 3] [--workers 2]

Reads the run's per-episode records (``RUN/episodes/*.json``), whose move logs say where each
object stood, its nearest neighbour, and every grasp refused and tried. With ``--replay`` each
failed episode is run again in a fresh process (records of an older run gain their move logs
this way; a replay that ends otherwise is flagged), and up to ``--sheets`` of each group are run
once more and photographed close up: a contact sheet of each failed grasp, when the fingers
closed and a second later. Written to ``--out``: ``failures.md`` (the tables), ``failures.json``
and ``sheets/*.png``. Runs on the ``test`` suite are refused: failures are analysed on ``dev`` only.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import re
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw
from tqdm import tqdm

from benchmarks.common import machine, write_json
from fetch_tidy import atomic
from fetch_tidy.constants import PREFIX
from fetch_tidy.errors import ConfigError
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_one
from fetch_tidy.harness.suites import MAX_EPISODES

#: Steps to photograph in an episode: step -> (label, the spot (x, y) looked at).
Shots = dict[int, tuple[str, tuple[float, float]]]


def cause_group(cause: str) -> str:
    """A failure cause without the object's name: ``grasp/place: grasp missed (...)``."""
    return re.sub(r"\d{3}_[a-z_]+: ", "", cause)


def first_failed_try(record: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any] | None] | None:
    """The first move of the episode that did not go as planned, and its first failed try (None: refused)."""
    for move in record.get("move_log", []):
        bad = [t for t in move["tries"] if t["outcome"] != "placed"]
        if bad:
            return move, bad[0]
        if not move["placed"]:
            return move, None
    return None


def film(cfg: BenchmarkConfig, failed: list[dict[str, Any]], per_group: int, out: Path, workers: int) -> None:
    """Photograph up to ``per_group`` replayed failures of each first-failure group: a contact sheet of each."""
    chosen: Counter[str] = Counter()
    todo = []
    for r in failed:
        first = first_failed_try(r)
        group = "?" if first is None else (first[1] or first[0])["reason"]
        if chosen[group] < per_group:
            chosen[group] += 1
            todo.append(r)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(cfg, r["index"], shots(r)) for r in todo]
    for r, (again, tiles) in tqdm(
        zip(todo, _fresh(jobs, workers, _photograph), strict=True), total=len(jobs), desc="photographing"
    ):
        if (again["success"], again["failure_cause"]) != (r["success"], r["failure_cause"]):
            tiles = [_labelled(t, "(this replay ended otherwise than the analysed one)") for t in tiles]
        write_sheet(tiles, out / f"ep{r['index']:04d}.png")


def shots(record: dict[str, Any]) -> Shots:
    """Steps to photograph in an episode: when the fingers closed on each failed grasp (up to five)
    and a second later, with a label and the spot looked at."""
    out: Shots = {}
    for e in record.get("topples", [])[:2]:
        what = f"{e['object'][4:]} falls, last touched by {e['last_touched_by'][:28]}"
        for before in (12, 4, 0):
            out[max(1, e["step"] - before)] = (f"-{before} steps: {what}" if before else what, tuple(e["at"]))
    for move in record.get("move_log", []):
        for t in move["tries"]:
            if t["outcome"] != "placed" and t["closed_at_step"] >= 0 and len(out) < 10:
                where = (move["start"][0], move["start"][1])
                what = f"{move['object'][4:]}: {t['reason'][:40]}"
                out[t["closed_at_step"]] = (f"closed: {what}", where)
                out[t["closed_at_step"] + 25] = (f"1 s later: {what}", where)
    return out


class Photographer:
    """Renders close-ups of the table at chosen steps of an episode (a free camera aimed at a spot)."""

    def __init__(self, env: Any, wanted: Shots, size: tuple[int, int] = (384, 288)) -> None:
        import mujoco

        self.core = env.unwrapped
        self.wanted, self.step = wanted, 0
        self.renderer = mujoco.Renderer(self.core.model, size[1], size[0])
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 0.75, 200.0, -40.0
        self.tiles: list[np.ndarray] = []

    def shoot(self, label: str, where: tuple[float, float]) -> None:
        table = self.core.config.table
        self.camera.lookat[:] = (where[0], where[1], table.height + 0.06)
        self.renderer.update_scene(self.core.data, self.camera)
        self.tiles.append(_labelled(self.renderer.render(), label))

    def __call__(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self.step += 1
        if self.step in self.wanted:
            self.shoot(*self.wanted[self.step])


def _photograph(
    job: tuple[BenchmarkConfig, int, Shots],
) -> tuple[dict[str, Any], list[np.ndarray]]:
    cfg, index, wanted = job
    made: list[Photographer] = []

    def watcher(env: Any) -> Photographer:
        made.append(Photographer(env, wanted))
        return made[-1]

    record = run_one(cfg, index, None, watcher=watcher).to_json()
    return record, made[0].tiles


def write_sheet(tiles: list[np.ndarray], out: Path, cols: int = 4) -> None:
    """The tiles side by side, ``cols`` to a row, as one PNG."""
    if not tiles:
        return
    cols = min(cols, len(tiles))
    rows = math.ceil(len(tiles) / cols)
    h, w, _ = tiles[0].shape
    sheet = np.zeros((rows * h, cols * w, 3), np.uint8)
    for i, tile in enumerate(tiles):
        sheet[(i // cols) * h : (i // cols + 1) * h, (i % cols) * w : (i % cols + 1) * w] = tile
    with atomic.atomic_path(out) as tmp:
        Image.fromarray(sheet).save(tmp, format="PNG")


class ToppleWatch:
    """Finds when a standing object falls over, and what touched it last before.

    After each step: every object the robot or another object touches is noted (the table and the
    floor are not); the first time an object that stood upright tilts past ``tilt_deg``, the step,
    the object and its last toucher (and how many steps before) are recorded.
    """

    def __init__(self, env: Any, tilt_deg: float = 30.0) -> None:
        import mujoco

        self.mj = mujoco
        self.core = env.unwrapped
        self.limit = math.radians(tilt_deg)
        scene = self.core.scene
        self.n = len(self.core.object_names)
        self.bodies = [int(b) for b in scene.slot_bodies[: self.n]]
        self.slot_of = {b: i for i, b in enumerate(self.bodies)}
        m = self.core.model
        self.robot = {b for b in range(m.nbody) if (self._name(b) or "").startswith(PREFIX)}
        self.standing = [self._tilt(i) < math.radians(10) for i in range(self.n)]
        self.last_touch: dict[int, tuple[int, str]] = {}
        self.step = 0
        self.events: list[dict[str, Any]] = []

    def _tilt(self, slot: int) -> float:
        w, x, y, z = self.core.data.xquat[self.bodies[slot]]
        return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))

    def _name(self, body: int) -> str:
        m = self.core.model
        if body in self.slot_of:
            return f"{self.core.object_names[self.slot_of[body]]} (slot {self.slot_of[body]})"
        return self.mj.mj_id2name(m, self.mj.mjtObj.mjOBJ_BODY, body) or f"body {body}"

    def __call__(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self.step += 1
        m, d = self.core.model, self.core.data
        for k in range(d.ncon):
            b1, b2 = int(m.geom_bodyid[d.contact.geom1[k]]), int(m.geom_bodyid[d.contact.geom2[k]])
            for a, b in ((b1, b2), (b2, b1)):
                if a in self.slot_of and (b in self.slot_of or b in self.robot):
                    self.last_touch[self.slot_of[a]] = (self.step, self._name(b))
        for i in range(self.n):
            if self.standing[i] and self._tilt(i) > self.limit:
                self.standing[i] = False
                when, who = self.last_touch.get(i, (-1, "nothing"))
                x, y = (float(v) for v in d.xpos[self.bodies[i]][:2])
                self.events.append(
                    {
                        "step": self.step,
                        "object": self.core.object_names[i],
                        "slot": i,
                        "at": [round(x, 3), round(y, 3)],
                        "last_touched_by": who,
                        "touched_steps_before": None if when < 0 else self.step - when,
                    }
                )


def _run(job: tuple[BenchmarkConfig, int, str | None]) -> dict[str, Any]:
    cfg, index, video = job
    made: list[ToppleWatch] = []

    def watcher(env: Any) -> ToppleWatch:
        made.append(ToppleWatch(env))
        return made[-1]

    record = run_one(cfg, index, video, watcher=watcher).to_json()
    record["topples"] = made[0].events
    return record


def _fresh(jobs: list[Any], workers: int, fn: Callable[[Any], Any] = _run) -> Iterator[Any]:
    """``fn`` of each of ``jobs``, in order, each episode in a fresh process (as the benchmark runs them)."""
    with mp.get_context("spawn").Pool(max(1, min(workers, len(jobs))), maxtasksperchild=1) as pool:
        yield from pool.imap(fn, jobs)


def _labelled(frame: np.ndarray, label: str) -> np.ndarray:
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    draw.rectangle((0, 0, img.width, 18), fill=(0, 0, 0))
    draw.text((4, 3), label, fill=(255, 255, 255))
    return np.asarray(img)


def situation(move: dict[str, Any]) -> str:
    """Where the object stood: neighbour distance, tilt, reach (distance from the robot's base)."""
    x, y, yaw, tilt = move["start"]
    near = "-" if move["nearest_m"] is None else f"{move['nearest_m'] * 100:.0f} cm"
    return f"nearest {near}, tilt {tilt:.0f} deg, yaw {yaw:.0f} deg, reach {math.hypot(x, y):.2f} m"


def tables(failed: list[dict[str, Any]], n_episodes: int, all_records: list[dict[str, Any]]) -> str:
    """The markdown tables of the failures."""
    lines = [f"{len(failed)} of {n_episodes} episodes failed.", ""]
    by_cause = Counter(cause_group(r["failure_cause"]) for r in failed)
    lines += ["## Final cause (the benchmark's stage and reason)", "", "| cause | episodes |", "|---|---|"]
    lines += [f"| {c} | {n} |" for c, n in by_cause.most_common()]
    lines += _first_wrong(failed) + _topples(failed) + _episodes(failed) + _retries(all_records)
    return "\n".join(lines) + "\n"


def _first_wrong(failed: list[dict[str, Any]]) -> list[str]:
    roots: Counter[str] = Counter()
    root_objects: dict[str, Counter[str]] = defaultdict(Counter)
    for r in failed:
        first = first_failed_try(r)
        if first is None:
            continue
        move, t = first
        why = (t["reason"] if t else move["reason"]) or "?"
        roots[why] += 1
        root_objects[why][move["object"]] += 1
    if not roots:
        return []
    lines = ["", "## First thing that went wrong (first failed try or refused move)", ""]
    lines += ["| what | episodes | objects |", "|---|---|---|"]
    for why, n in roots.most_common():
        objs = ", ".join(f"{o} {k}" for o, k in root_objects[why].most_common())
        lines += [f"| {why} | {n} | {objs} |"]
    return lines


def _topples(failed: list[dict[str, Any]]) -> list[str]:
    topples = [e for r in failed for e in r.get("topples", [])[:1]]
    if not topples:
        return []
    lines = ["", "## The first object that fell over in each failed episode, and what touched it last", ""]
    lines += [
        "| last touched by | episodes | objects | steps between touch and fall (median) |",
        "|---|---|---|---|",
    ]
    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for e in topples:
        by[re.sub(r" \(slot \d+\)", "", e["last_touched_by"])].append(e)
    for who, es in sorted(by.items(), key=lambda kv: -len(kv[1])):
        objs = ", ".join(f"{o} {k}" for o, k in Counter(e["object"] for e in es).most_common())
        gaps = [e["touched_steps_before"] for e in es if e["touched_steps_before"] is not None]
        gap = f"{np.median(gaps):.0f}" if gaps else "-"
        lines += [f"| {who} | {len(es)} | {objs} | {gap} |"]
    fell = sum(bool(r.get("topples")) for r in failed)
    return lines + ["", f"An object fell over in {fell} of the {len(failed)} failed episodes replayed."]


def _episodes(failed: list[dict[str, Any]]) -> list[str]:
    lines = ["", "## Failed episodes", "", "| episode | seed | objects | first failure | situation | refused |"]
    lines += ["|---|---|---|---|---|---|"]
    for r in failed:
        first = first_failed_try(r)
        if first is None:
            lines += [f"| {r['index']} | {r['seed']} | {r['n_objects']} | {r['failure_cause']} | - | - |"]
            continue
        move, t = first
        what = f"{move['object']}: " + (t["reason"] if t else move["reason"])
        if t:
            what += f" (hand {t['hand_yaw_deg']:.0f} deg, grip {t['grip_height_m'] * 100:.1f} cm)"
        refused = ", ".join(f"{k} {v}" for k, v in move["refused"].items()) or "-"
        flag = "" if r.get("replay_matches", True) else " (replay differs)"
        lines += [f"| {r['index']}{flag} | {r['seed']} | {r['n_objects']} | {what} | {situation(move)} | {refused} |"]
    return lines


def _retries(all_records: list[dict[str, Any]]) -> list[str]:
    retries: Counter[str] = Counter()
    grasps: Counter[str] = Counter()
    for r in all_records:
        for move in r.get("move_log", []):
            grasps[move["object"]] += len(move["tries"])
            retries[move["object"]] += sum(t["outcome"] == "retry" for t in move["tries"])
    if not grasps:
        return []
    lines = ["", "## Grasp attempts that had to be retried, by object (all episodes with a move log)", ""]
    lines += ["| object | attempts | retried |", "|---|---|---|"]
    return lines + [f"| {o} | {grasps[o]} | {retries[o]} |" for o in sorted(grasps)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True, help="a benchmark output folder")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--replay", action="store_true", help="run each failed episode again, filmed")
    p.add_argument("--sheets", type=int, default=3, help="contact sheets per first-failure group (with --replay)")
    p.add_argument("--workers", type=int, default=1, help="episodes replayed at a time")
    args = p.parse_args()
    settings = json.loads((args.run / "settings.json").read_text())
    if settings.get("suite") != "dev":
        raise SystemExit(f"{args.run} is not a dev-suite run (suite={settings.get('suite')!r}); analyse dev runs only")
    records = [json.loads(f.read_text()) for f in sorted((args.run / "episodes").glob("ep*.json"))]
    failed = [r for r in records if not r["success"]]
    if args.replay and failed:
        cfg = BenchmarkConfig.from_key(settings, episodes=MAX_EPISODES)
        jobs = [(cfg, r["index"], None) for r in failed]  # the records, with their move logs
        for k, again in enumerate(tqdm(_fresh(jobs, args.workers), total=len(jobs), desc="replaying failures")):
            again["replay_matches"] = (again["success"], again["failure_cause"]) == (False, failed[k]["failure_cause"])
            failed[k] = again
        film(cfg, failed, args.sheets, args.out / "sheets", args.workers)
    body = tables(failed, len(records), failed if args.replay else records)
    head = f"# Failures of `{args.run.name}`\n\nSettings: {json.dumps(settings)}\n\n"
    args.out.mkdir(parents=True, exist_ok=True)
    atomic.write_text(args.out / "failures.md", head + body)
    write_json(args.out / "failures.json", {"settings": settings, "machine": machine(), "failed": failed})
    print(head + body)


if __name__ == "__main__":
    try:
        main()
    except ConfigError as exc:
        raise SystemExit(str(exc)) from exc
