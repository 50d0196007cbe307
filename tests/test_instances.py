"""The instance stage: centre targets, its training, the counters, and touching objects counted apart."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.counters import ComponentCounter, held_to, make_counter
from fetch_tidy.imagine.networks.instances import heatmap_peaks
from fetch_tidy.imagine.training.instances import InstancesConfig, InstancesTrainer, boundary_noise, centre_targets
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_TABLE

A = SEG_FIRST_OBJECT + 2


def _touching() -> tuple[torch.Tensor, torch.Tensor]:
    """A mask with two touching 6x6 objects of one class (instances 8 and 9) and one apart."""
    sem = torch.full((1, 32, 48), SEG_TABLE)
    inst = torch.zeros((1, 32, 48), dtype=torch.long)
    for k, (y, x) in enumerate(((10, 10), (10, 16), (20, 34))):
        sem[0, y : y + 6, x : x + 6] = A
        inst[0, y : y + 6, x : x + 6] = SEG_FIRST_OBJECT + k
    return sem, inst


def test_centre_targets_peak_once_per_object_even_where_objects_touch():
    sem, inst = _touching()
    target = centre_targets(inst, sem, sigma=1.0)
    assert target.shape == (1, 10, 32, 48)
    logits = torch.logit(target.clamp(1e-4, 1 - 1e-4))
    found = heatmap_peaks(logits, 0.5)[0]
    assert sorted((c, x, y) for c, x, y in found) == [(A, 12.0, 12.0), (A, 18.0, 12.0), (A, 36.0, 22.0)]
    assert ComponentCounter().count(sem.numpy())[0][A] == 2  # one blob for the two touching objects


def test_boundary_noise_flips_only_boundary_pixels():
    sem, _ = _touching()
    noisy = boundary_noise(sem, 1.0, torch.Generator().manual_seed(0))
    changed = noisy != sem
    assert changed.any()
    interior = torch.zeros_like(changed)
    interior[0, 21:25, 35:39] = True  # the lone object's inner pixels have no other neighbour
    assert not (changed & interior).any()


def test_training_lowers_the_focal_loss(tiny_pairs, tmp_path):
    trainer = InstancesTrainer(tiny_pairs, tmp_path / "run", InstancesConfig(steps=40, batch=4, ngf=4, lr=3e-3))
    trainer.train(progress=False)
    losses = [r["focal"] for r in trainer.log]
    assert np.mean(losses[-5:]) < 0.5 * np.mean(losses[:5])


def test_counters_are_chosen_by_name_with_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="components"):
        make_counter("learned", tmp_path)  # no instances.pt there
    with pytest.raises(ConfigError, match="learned, components"):
        make_counter("guess", tmp_path)
    assert make_counter("components", tmp_path, {A: 36.0}).count(np.full((8, 8), A))[0][A] == 2


def test_the_shipped_instance_stage_counts_touching_objects_apart():
    """Three tuna cans and two sugar boxes standing side by side, touching: one blob per class to
    connected components, five objects to the shipped instance stage. (Two boxes touching one
    behind the other, the far one mostly hidden, are not yet told apart reliably.)"""
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.scene.catalog import OBJECT_NAMES

    names = ["007_tuna_fish_can"] * 3 + ["004_sugar_box"] * 2
    env = FetchTidyEnv(control="joint", arm_start="tucked", min_objects=5, max_objects=5)
    try:
        env.reset(seed=0, options={"objects": names})
        poses = [(0.55, 0.10 + 0.087 * k, 0.0) for k in range(3)] + [(0.70, -0.25 + 0.094 * k, 0.0) for k in range(2)]
        env.arrange(poses)
        mask = env.render_images("top", 128, 96, ("segmentation",))["segmentation"][0]
    finally:
        env.close()
    tuna, sugar = (SEG_FIRST_OBJECT + OBJECT_NAMES.index(n) for n in ("007_tuna_fish_can", "004_sugar_box"))
    blobs = ComponentCounter().count(mask)[0]
    assert blobs[tuna] < 3 and blobs[sugar] < 2  # the objects touch in the image
    counted = make_counter("learned").count(mask)[0]
    assert counted == {tuna: 3, sugar: 2}


def test_found_objects_are_held_to_the_ones_known_to_be_there():
    """Within a class, each known object keeps the centre nearest it; a centre no known object takes
    is dropped and a known object no centre was found for is added where it is seen."""
    sugar, tuna, soup = SEG_FIRST_OBJECT + 2, SEG_FIRST_OBJECT + 5, SEG_FIRST_OBJECT + 3
    found = [(sugar, 10.0, 10.0), (tuna, 50.0, 40.0), (sugar, 14.0, 11.0), (sugar, 80.0, 20.0)]
    known = [(sugar, 79.0, 21.0), (sugar, 13.0, 10.0), (tuna, 49.0, 41.0), (soup, 30.0, 60.0)]
    out, dropped, added = held_to(found, known)
    assert out == [(tuna, 50.0, 40.0), (sugar, 14.0, 11.0), (sugar, 80.0, 20.0), (soup, 30.0, 60.0)]
    assert dict(dropped) == {sugar: 1} and dict(added) == {soup: 1}
    assert held_to(found, []) == ([], {sugar: 3, tuna: 1}, {})
    assert held_to(found, found)[0] == found
