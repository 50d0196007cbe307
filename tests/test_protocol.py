"""The evaluation protocol: frozen test sets from their own seed stream, read only by the final
evaluation; object multisets held out of training by a fixed rule."""

from __future__ import annotations

import functools
import shlex

import pytest

from fetch_tidy.cli import main
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.generate import GenerateConfig, generate, remake_command
from fetch_tidy.data.protocol import HELD_OUT_ONE_IN, held_out, multiset_key, pair_seed, split_of
from fetch_tidy.data.shards import read_shard
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.evaluation.test_set import FrozenTestSet, check_unread, log_reading, set_digest
from fetch_tidy.scene.catalog import OBJECT_NAMES

SETTINGS = {"object_set": "proxy", "min_objects": 2, "max_objects": 4, "control": "joint", "arm_start": "tucked"}


def _make(root, **kw):
    cfg = GenerateConfig(pairs=4, views=("top",), size=(32, 24), seed=3, shard_size=2, **kw)
    generate(root, cfg, functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS, progress=False)
    return root


@pytest.fixture(scope="module")
def test_set(tmp_path_factory):
    return _make(tmp_path_factory.mktemp("protocol") / "test", role="test", multisets="unseen")


def test_a_test_set_is_refused_by_what_trains_and_selects(test_set):
    for split in ("train", "val", "all"):
        with pytest.raises(ConfigError, match="frozen test set"):
            PairDataset(test_set, split)
    from fetch_tidy.imagine.training.trainer import StyledPairs

    with pytest.raises(ConfigError, match="frozen test set"):
        StyledPairs([test_set], "train", "top")
    with pytest.raises(ConfigError, match="set of their own"):
        PairDataset(test_set, "test")
    assert len(FrozenTestSet(test_set)) == 4  # the final evaluation's reader serves every pair


def test_the_final_reader_refuses_a_train_set(tmp_path):
    with pytest.raises(ConfigError, match="train set"):
        FrozenTestSet(_make(tmp_path / "train"))


def test_test_seeds_are_their_own_stream():
    train = {pair_seed(s, i) for s in range(20) for i in range(200)}
    test = {pair_seed(s, i, "test") for s in range(20) for i in range(200)}
    assert not train & test
    assert pair_seed(3, 5) == pair_seed(3, 5, "train", 0) != pair_seed(3, 5, "train", 1)
    assert [split_of(i) for i in range(10)] == ["train"] * 8 + ["val"] * 2


def test_the_multiset_rule_holds_out_a_fixed_share_and_ignores_order():
    sets = [
        [OBJECT_NAMES[a], OBJECT_NAMES[b], OBJECT_NAMES[c]] for a in range(10) for b in range(10) for c in range(10)
    ]
    assert held_out(sets[123]) == held_out(list(reversed(sets[123])))
    assert multiset_key(["b", "a", "a"]) == "a+a+b"
    share = sum(held_out(s) for s in sets) / len(sets)
    assert abs(share - 1 / HELD_OUT_ONE_IN) < 0.05


def test_sets_hold_only_the_multisets_they_may(test_set, tmp_path):
    seen = _make(tmp_path / "seen", multisets="seen")
    for root, want in ((test_set, True), (seen, False)):
        for shard in (0, 1):
            data = read_shard(root, shard)
            for classes in data["classes"]:
                names = [OBJECT_NAMES[c] for c in classes if c >= 0]
                assert held_out(names) is want, names


def test_a_final_reading_is_logged_and_not_repeated(test_set, tmp_path):
    log = tmp_path / "log.md"
    check_unread(log, "abc")  # nothing logged yet
    log_reading(
        log,
        "abc",
        "fetch-tidy evaluate imagine --final",
        {"a.pt": "0" * 64},
        {"t": set_digest(test_set)},
        "| m | 1 |",
        {"torch": "x"},
        [remake_command(test_set)],
        commit="1234abc",
    )
    assert "commit 1234abc\n" in log.read_text()
    assert "- key: `abc`" in log.read_text() and "| m | 1 |" in log.read_text()
    assert f"  - `{remake_command(test_set)}`" in log.read_text()
    with pytest.raises(ConfigError, match="once"):
        check_unread(log, "abc")
    check_unread(log, "abd")


def test_the_logged_command_remakes_a_test_set_with_its_digest(test_set, tmp_path):
    """A lost test set is rebuilt from the command its final reading logged, and its digest shows it
    is the same set; a set made with another seed is not."""
    cmd = remake_command(test_set)
    assert "--role test" in cmd and "--multisets unseen" in cmd and "--object-set proxy" in cmd
    again = tmp_path / "again"
    argv = shlex.split(cmd.replace(f"--out {test_set}", f"--out {again}"))
    assert argv[:3] == ["fetch-tidy", "data", "generate"]
    assert main(argv[1:]) == 0
    assert set_digest(again) == set_digest(test_set)
    other = tmp_path / "other"
    reseeded = cmd.replace(f"--out {test_set}", f"--out {other}").replace("--seed 3", "--seed 4")
    assert main(shlex.split(reseeded)[1:]) == 0
    assert set_digest(other) != set_digest(test_set)
