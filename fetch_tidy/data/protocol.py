"""The evaluation protocol of the paired dataset: which scenes a model may learn from and which only measure it.

Every dataset folder has a **role**, fixed when it is generated (``fetch-tidy data generate --role``):

* ``train``: pairs a model learns from and is chosen on. Its pairs are split by scene
  (:func:`split_of`): eight of every ten train, two validate (model and training choices).
* ``test``: a frozen set, drawn from its own seed stream (:func:`pair_seed`), so no ``train``
  set of any seed holds one of its scenes. Training and model-selection code cannot read it:
  :class:`~fetch_tidy.data.dataset.PairDataset` refuses it, and only the final evaluation
  (``fetch-tidy evaluate imagine --final``), which logs each reading, opens it.

A set also says which object **multisets** it holds (``--multisets``): every multiset of
object names is, by a fixed hash of its sorted names (:func:`held_out`), either *seen* (a
training set may hold it) or *held out* (one in :data:`HELD_OUT_ONE_IN`; only an ``unseen`` set
holds it). A model trained on ``seen`` sets has never met an ``unseen`` set's object multisets.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

import numpy as np

from fetch_tidy import checks

#: What a dataset is for.
ROLES = ("train", "test")
#: Which object multisets a dataset holds: any, only those a training set may hold, only the held-out ones.
MULTISETS = ("all", "seen", "unseen")
#: One object multiset in this many is held out of training.
HELD_OUT_ONE_IN = 5
#: Seed-stream tag of test sets: a test pair's seed never equals a train pair's, whatever the base seeds.
TEST_STREAM = 0x7E57
#: Draws a generator makes for one pair before giving up on the multiset rule.
MAX_DRAWS = 200


def multiset_key(names: Iterable[str]) -> str:
    """A scene's object multiset as text: its object names, sorted, joined by ``+``."""
    return "+".join(sorted(names))


def held_out(names: Iterable[str]) -> bool:
    """Whether the object multiset of ``names`` is held out of training (a fixed hash rule)."""
    digest = hashlib.sha256(multiset_key(names).encode()).digest()
    return int.from_bytes(digest[:8], "big") % HELD_OUT_ONE_IN == 0


def admits(multisets: str, names: Iterable[str]) -> bool:
    """Whether a dataset holding ``multisets`` (one of :data:`MULTISETS`) may hold a scene of ``names``."""
    checks.choice("multisets", multisets, MULTISETS)
    if multisets == "all":
        return True
    return held_out(names) == (multisets == "unseen")


def pair_seed(seed: int, index: int, role: str = "train", draw: int = 0) -> int:
    """Env seed of pair ``index`` of a set with base ``seed`` and ``role``; ``draw`` counts the
    draws the multiset rule turned down (0 first)."""
    checks.choice("role", role, ROLES)
    words = [seed, index] + ([TEST_STREAM] if role == "test" else []) + ([draw] if draw else [])
    return int(np.random.SeedSequence(words).generate_state(1)[0])


def split_of(index: int) -> str:
    """Split of pair ``index`` of a ``train`` set: pairs 8 and 9 of every ten validate, the rest train.

    Splits are by scene: a pair (its messy scene and its tidy twin) is in exactly one split.
    """
    return "val" if index % 10 >= 8 else "train"
