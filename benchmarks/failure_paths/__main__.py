"""``python -m benchmarks.failure_paths [--out DIR] [--groups env,cli,faults]``: run the probe, write
``OUT/failure_paths.json`` and the "failure-paths" section of ``benchmarks/RESULTS.md``; exit 1
when a case fails."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from benchmarks.common import OUTPUT, RESULTS_MD, key_versions, machine, replace_section, write_json
from benchmarks.failure_paths import Case, Verdict, play

#: The bars: at least this many cases per group.
LEAST = {"env": 150, "cli": 100, "faults": 60}


def probe(groups: tuple[str, ...], work: Path) -> list[Verdict]:
    """Every case of ``groups``, played in ``work``."""
    from benchmarks.failure_paths import cli_inputs, env_inputs, faults
    from fetch_tidy.data.generate import GenerateConfig, generate
    from fetch_tidy.envs import FetchTidyEnv

    chosen: list[Case] = []
    env = FetchTidyEnv(**env_inputs.SMALL)
    if "env" in groups:
        chosen += env_inputs.cases(env)
    if "cli" in groups:
        data = work / "data"
        cfg = GenerateConfig(pairs=10, views=("top",), size=(48, 32), seed=1, shard_size=5)
        import functools

        generate(data, cfg, functools.partial(FetchTidyEnv, **faults.TINY), dict(faults.TINY), progress=False)
        chosen += cli_inputs.cases(work, data)
    if "faults" in groups:
        chosen += faults.cases(work / "faults")
    logging.disable(logging.WARNING)  # the recoveries warn, as they should; the verdicts say what happened
    try:
        return [play(c) for c in tqdm(chosen, desc="failure paths", unit="case")]
    finally:
        logging.disable(logging.NOTSET)
        env.close()


def section(verdicts: list[Verdict], command: str) -> str:
    """The RESULTS.md section: per group the cases that passed, and every case that did not."""
    info = machine()
    lines = [
        "## Failure paths (bad inputs and injected faults)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. {key_versions(info['packages'])}.",
        "",
        "An input passes when it gets fetch-tidy's own error naming it (the CLI: one `error:` line, exit 2 or 1,",
        "no traceback); a fault passes when it is survived: a clear error naming the file, or the file made",
        "again whole, with nothing lost. Cases: `benchmarks/failure_paths/`.",
        "",
        "| group | cases | passed | bar |",
        "|---|---|---|---|",
    ]
    for group, least in LEAST.items():
        mine = [v for v in verdicts if v.group == group]
        if mine:
            ok = sum(v.passed for v in mine)
            lines.append(f"| {group} | {len(mine)} | {ok} | at least {least} cases, every one passed |")
    failed = [v for v in verdicts if not v.passed]
    lines += ["", f"Failed: {len(failed)}." if failed else "Failed: none."]
    lines += [f"- {v.group} `{v.name}`: {v.what}" for v in failed]
    return "\n".join(lines) + "\n"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=OUTPUT / "failure_paths")
    p.add_argument("--groups", default="env,cli,faults", help="comma-separated: env, cli, faults")
    args = p.parse_args()
    groups = tuple(g for g in args.groups.split(",") if g)
    unknown = [g for g in groups if g not in LEAST]
    if unknown:
        p.error(f"--groups {args.groups!r}; allowed: {', '.join(LEAST)}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory(prefix="failure-paths-") as work:
        verdicts = probe(groups, Path(work))
    command = "python -m benchmarks.failure_paths " + " ".join(sys.argv[1:])
    write_json(args.out / "failure_paths.json", {"command": command, "cases": [asdict(v) for v in verdicts]})
    body = section(verdicts, command.strip())
    if set(groups) == set(LEAST):
        replace_section(RESULTS_MD, "failure-paths", body)
    print(body)
    return 0 if all(v.passed for v in verdicts) else 1


if __name__ == "__main__":
    raise SystemExit(main())
