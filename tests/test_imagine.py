"""Goal-imagination networks and losses: shapes, gradients, the structural loss in the objective, learning."""

from __future__ import annotations

import numpy as np
import torch
from torch.nn import functional as F

from fetch_tidy.imagine.counters import ComponentCounter
from fetch_tidy.imagine.networks.pix2pixhd import GlobalGenerator, LocalEnhancer, MultiscaleDiscriminator
from fetch_tidy.imagine.networks.structure import LatentDiscriminator, StructureTextureEncoder
from fetch_tidy.imagine.training.losses import feature_matching, latent_loss_d, latent_loss_g, multiscale_gan
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES

C = NUM_SEG_CLASSES


def _masks(seed: int, b: int = 2, h: int = 48, w: int = 64) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    labels = torch.randint(0, C, (b, h // 8, w // 8), generator=g)
    labels = labels.repeat_interleave(8, 1).repeat_interleave(8, 2)
    return F.one_hot(labels, C).permute(0, 3, 1, 2).float()


def test_generators_and_discriminators_run_forward_and_backward():
    torch.manual_seed(0)
    x = _masks(1)
    for g in (GlobalGenerator(C, C, ngf=8, n_down=3, n_blocks=2), LocalEnhancer(C, C, ngf=4, n_down=2, n_blocks=1)):
        y = g(x)
        assert y.shape == (2, C, 48, 64)
        y.mean().backward()
        assert all(p.grad is not None for p in g.parameters())
    d = MultiscaleDiscriminator(2 * C, ndf=8, n_layers=3, n_scales=3)
    outs = d(torch.cat([x, x], 1))
    assert len(outs) == 3 and all(len(o) == 4 for o in outs)
    assert outs[1][-1].shape[-1] < outs[0][-1].shape[-1]  # the second scale sees a smaller image
    enc = StructureTextureEncoder(C, ch=8, s_ch=4, t_ch=16)
    s, t = enc(x)
    assert s.shape == (2, 4, 6, 8) and t.shape == (2, 16)


def test_feature_matching_is_zero_for_identical_inputs_and_positive_otherwise():
    torch.manual_seed(0)
    d = MultiscaleDiscriminator(C, ndf=8)
    a, b = _masks(1), _masks(2)
    assert feature_matching(d(a), d(a)).item() == 0.0
    assert feature_matching(d(a), d(b)).item() > 0.0


def _generator_grads(lambda2: float) -> list[torch.Tensor]:
    torch.manual_seed(0)
    g = GlobalGenerator(C, C, ngf=8, n_down=3, n_blocks=1)
    d = MultiscaleDiscriminator(2 * C, ndf=8, n_scales=2)
    enc = StructureTextureEncoder(C, ch=8, s_ch=4)
    dl = LatentDiscriminator(s_ch=4)
    messy, tidy = _masks(3), _masks(4)
    fake = torch.softmax(g(messy), 1)
    loss = multiscale_gan(d(torch.cat([messy, fake], 1)), real=True)
    loss = loss + 10.0 * feature_matching(d(torch.cat([messy, fake], 1)), d(torch.cat([messy, tidy], 1)))
    loss = loss + lambda2 * latent_loss_g(dl(enc(messy)[0], enc(fake)[0]))
    loss.backward()
    return [p.grad.clone() for p in g.parameters()]


def test_the_structural_loss_is_really_in_the_arrangement_objective():
    without, with_latent = _generator_grads(0.0), _generator_grads(1.0)
    assert any(not torch.allclose(a, b) for a, b in zip(without, with_latent, strict=True))
    real, fake = torch.tensor([3.0, 2.0]), torch.tensor([-3.0, -2.0])
    assert latent_loss_d(real, fake) < latent_loss_d(fake, real)  # the discriminator prefers telling them apart


def test_a_short_training_run_lowers_the_loss():
    torch.manual_seed(0)
    g = GlobalGenerator(C, C, ngf=8, n_down=2, n_blocks=1)
    opt = torch.optim.Adam(g.parameters(), lr=2e-3)
    x, target = _masks(5), _masks(6).argmax(1)
    losses = []
    for _ in range(25):
        loss = F.cross_entropy(g(x), target)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.7 * losses[0]


def test_every_inference_network_runs_forward_and_backward():
    from fetch_tidy.imagine.networks.arranger import Arranger
    from fetch_tidy.imagine.networks.segmenter import Segmenter
    from fetch_tidy.imagine.networks.swapping import CooccurrenceDiscriminator, random_patches
    from fetch_tidy.imagine.networks.texture import TextureRestorer
    from fetch_tidy.imagine.networks.translator import Translator

    torch.manual_seed(0)
    rgb = torch.rand(2, 3, 32, 48)
    mask = _masks(7, h=32, w=48).argmax(1)
    style = torch.tensor([0, 1])

    seg = Segmenter(ngf=4)
    arr = Arranger(ngf=4)
    texture = TextureRestorer(ch=16)
    nets = [
        (seg, seg(rgb), (2, C, 32, 48)),
        (arr, arr(mask, style, ComponentCounter().centres(mask.numpy())), (2, C, 32, 48)),
        (texture, texture(mask, rgb), (2, 3, 32, 48)),
    ]
    for arch in ("unet", "resnet"):
        tr = Translator(arch=arch, ngf=4)
        nets.append((tr, tr(rgb, style), (2, 3, 32, 48)))
    for net, y, shape in nets:
        assert y.shape == shape
        y.mean().backward()
        assert all(p.grad is not None for p in net.parameters()), type(net).__name__
    rgb_out = nets[2][1]
    assert rgb_out.min() >= 0 and rgb_out.max() <= 1
    co = CooccurrenceDiscriminator(ch=4, feat=8)
    refs = random_patches(rgb, 3, 8)
    assert refs.shape == (2, 3, 3, 8, 8)
    logit = co(refs[:, 0], refs)
    assert logit.shape == (2,)
    logit.sum().backward()
    assert all(p.grad is not None for p in co.parameters())


def test_the_arrangement_input_carries_the_style():
    from fetch_tidy.imagine.networks.arranger import Arranger

    torch.manual_seed(0)
    arr = Arranger(ngf=4)
    mask = _masks(8, b=1, h=32, w=48).argmax(1)
    found = ComponentCounter().centres(mask.numpy())
    a, b = arr(mask, torch.tensor([0]), found), arr(mask, torch.tensor([1]), found)
    assert not torch.allclose(a, b)


def test_objects_are_placed_one_peak_each_on_their_class_plane():
    import numpy as np

    from fetch_tidy.imagine.networks.tokens import object_tokens, placement_planes
    from fetch_tidy.imagine.training.pair_tokens import pair_objects
    from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT

    inst = np.zeros((32, 48), np.uint8)
    inst[4:8, 10:14] = SEG_FIRST_OBJECT + 0  # class 2, rank 0, centre (11.5, 5.5)
    inst[20:24, 30:36] = SEG_FIRST_OBJECT + 2  # class 2, rank 1
    inst[10:12, 40:42] = SEG_FIRST_OBJECT + 3  # class 5
    sem = np.zeros_like(inst)
    sem[inst > 0] = SEG_FIRST_OBJECT + 2
    cls, rank, xy, feats = pair_objects(np.stack([inst, inst]), sem, [2, -1, 2, 5])
    assert feats.shape == (3, 6) and feats[:, 5].tolist() == [1.0, 1.0, 1.0]
    assert cls == [2, 2, 5] and rank == [0, 1, 0]
    px = (np.array(xy)[:, 0] + 1) * 47 / 2
    assert np.allclose(px, [11.5, 32.5, 40.5])
    planes = placement_planes(
        torch.zeros(3, dtype=torch.long), torch.tensor(cls), torch.tensor(xy, dtype=torch.float32), 1, 32, 48
    )
    assert planes.shape == (1, C - SEG_FIRST_OBJECT, 32, 48)
    assert planes[0, 2].max() > 0.8 and planes[0, 5].max() > 0.8 and planes[0, 3].max() == 0
    peak = tuple(int(v) for v in (planes[0, 2] == planes[0, 2].max()).nonzero()[0])
    assert peak in ((5, 11), (5, 12), (6, 11), (6, 12))
    img, c, r = object_tokens(torch.tensor([[0, 0, 2, 0, 0, 1, 0, 0, 0, 0], [1] + [0] * 9]))
    assert img.tolist() == [0, 0, 0, 1] and c.tolist() == [2, 2, 5, 0] and r.tolist() == [0, 1, 0, 0]


def test_the_arranger_needs_the_found_objects_and_places_every_one():
    import pytest

    from fetch_tidy.errors import ConfigError
    from fetch_tidy.imagine.networks.arranger import Arranger
    from fetch_tidy.imagine.networks.tokens import object_tokens, scene_tokens

    torch.manual_seed(0)
    arr = Arranger(ngf=4)
    mask = _masks(3, h=32, w=48).argmax(1)
    style = torch.tensor([0, 1])
    with pytest.raises(ConfigError, match="found objects"):
        arr(mask, style)
    found = ComponentCounter().centres(mask.numpy())
    counts = scene_tokens(found, mask)[3]
    assert counts.shape == (2, C - 3) and counts.sum() > 0
    y = arr(mask, style, found)
    assert y.shape == (2, C, 32, 48)
    y.mean().backward()
    assert all(p.grad is not None for n, p in arr.named_parameters() if not n.startswith("placer")), "generator"
    img, cls, rank = object_tokens(counts)
    xy = arr.placer(img, cls, rank, counts, style)
    assert xy.shape == (int(counts.sum()), 2)
    xy.sum().backward()
    assert all(p.grad is not None for p in arr.placer.parameters())


def test_the_placer_sees_each_scene_as_a_set_of_its_own_objects():
    from fetch_tidy.imagine.networks.placer import Placer
    from fetch_tidy.imagine.networks.tokens import object_tokens

    torch.manual_seed(0)
    placer = Placer(width=32, layers=2)
    counts = torch.tensor([[2, 0, 1, 0, 0, 0, 0, 0, 0, 1], [0, 3, 0, 0, 0, 0, 1, 0, 0, 0]])
    style = torch.tensor([0, 1])
    img, cls, rank = object_tokens(counts)
    xy = placer(img, cls, rank, counts, style)
    # Tokens in any order get the same places: a scene is a set of objects.
    perm = torch.randperm(len(img))
    torch.testing.assert_close(placer(img[perm], cls[perm], rank[perm], counts, style), xy[perm])
    # A scene's places do not depend on the other scenes of the batch.
    alone = placer(*(t[img == 1] for t in (img, cls, rank)), counts, style)
    torch.testing.assert_close(alone, xy[img == 1])
    solo = placer(
        torch.zeros(int((img == 1).sum()), dtype=torch.long), cls[img == 1], rank[img == 1], counts[1:], style[1:]
    )
    torch.testing.assert_close(solo, xy[img == 1])
    # But they do depend on the scene's other objects.
    more = counts.clone()
    more[1, 4] = 1
    img2, cls2, rank2 = object_tokens(more)
    assert not torch.allclose(placer(img2, cls2, rank2, more, style)[img2 == 1][:3], xy[img == 1][:3])
    # No objects, no places.
    none = torch.zeros(1, 10, dtype=torch.long)
    assert placer(*object_tokens(none), none, style[:1]).shape == (0, 2)


def test_a_placer_that_reads_the_scene_moves_objects_with_where_they_stand():
    import pytest

    from fetch_tidy.errors import ConfigError
    from fetch_tidy.imagine.networks.arranger import Arranger
    from fetch_tidy.imagine.networks.tokens import scene_tokens
    from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_TABLE

    torch.manual_seed(0)
    arr = Arranger(ngf=4, reads_scene=True)
    mask = torch.full((1, 32, 48), SEG_TABLE)
    mask[0, 4:10, 4:10] = SEG_FIRST_OBJECT + 1
    moved = torch.full((1, 32, 48), SEG_TABLE)
    moved[0, 20:26, 36:42] = SEG_FIRST_OBJECT + 1
    style = torch.tensor([3])
    place = {}
    for name, m in (("here", mask), ("there", moved)):
        found = ComponentCounter().centres(m.numpy())
        img, cls, rank, counts, where = scene_tokens(found, m)
        assert where[:, 5].tolist() == [1.0] and where[0, 2] > 0  # present, with its area
        with pytest.raises(ConfigError, match="instance_features"):
            arr.placer(img, cls, rank, counts, style)
        place[name] = arr.placer(img, cls, rank, counts, style, where)
    torch.testing.assert_close(place["here"], place["there"])  # a fresh placer starts as one that does not read it
    torch.nn.init.normal_(arr.placer.where.weight)
    with torch.no_grad():
        for name, m in (("here", mask), ("there", moved)):
            img, cls, rank, counts, where = scene_tokens(ComponentCounter().centres(m.numpy()), m)
            place[name] = arr.placer(img, cls, rank, counts, style, where)
    assert not torch.allclose(place["here"], place["there"])


def test_a_line_order_placer_counts_what_comes_before_each_object_in_its_styles_order():
    from fetch_tidy.imagine.networks.placer import Placer
    from fetch_tidy.imagine.networks.tokens import KEY_SCALE, MAX_COUNT, object_tokens
    from fetch_tidy.scene.catalog import OBJECT_NAMES
    from fetch_tidy.scene.tidy import oriented_extents

    torch.manual_seed(0)
    plain, ordered = Placer(width=32, layers=2), Placer(width=32, layers=2, line_order=True)
    ordered.load_state_dict(plain.state_dict(), strict=False)
    counts = torch.tensor([[2, 0, 1, 0, 0, 0, 0, 0, 0, 1]])
    img, cls, rank = object_tokens(counts)
    style = torch.tensor([0])
    # The order's features start at zero weight: a placer given a line order keeps its places.
    torch.testing.assert_close(ordered(img, cls, rank, counts, style), plain(img, cls, rank, counts, style))
    # The keys learn: the features carry gradients to them.
    ordered.order_features(img, cls, rank, style)[:, 1].sum().backward()
    assert ordered.key.weight.grad is not None and ordered.key.weight.grad[[0, 2, 9]].abs().min() > 1e-3
    # The order is hard (the features are exact counts and lengths): class 9 first, then class 2,
    # then class 0's two in rank order.
    with torch.no_grad():
        ordered.key.weight[[9, 2, 0], 0] = torch.tensor([-1.0, 0.0, 1.0]) / KEY_SCALE
    f = ordered.order_features(img, cls, rank, style)
    length = [10 * oriented_extents(OBJECT_NAMES[c])[2] for c in cls.tolist()]  # tokens: 0, 0, 2, 9
    torch.testing.assert_close(f[:, 0] * MAX_COUNT, torch.tensor([2.0, 3.0, 1.0, 0.0]))
    torch.testing.assert_close(
        f[:, 1], torch.tensor([length[3] + length[2], length[3] + length[2] + length[0], length[3], 0.0])
    )
    torch.testing.assert_close(f[:, 2], torch.full((4,), sum(length)))
    # Another style has keys of its own: its order is not rows'.
    f_other = ordered.order_features(img, cls, rank, torch.tensor([2]))
    assert not torch.allclose(f_other[:, 0], f[:, 0])


def _bar_mask(h: int = 24, w: int = 32, cls: int = 5) -> torch.Tensor:
    """A table with one bar of class id ``cls`` (rows 8-15, columns 4-19) and a lone box of the next class."""
    from fetch_tidy.scene.catalog import SEG_TABLE

    mask = torch.full((1, h, w), SEG_TABLE, dtype=torch.long)
    mask[0, 8:16, 4:20] = cls
    mask[0, 8:16, 24:30] = cls + 1
    return mask


def _to_xy(px: list[float], py: list[float], h: int = 24, w: int = 32) -> torch.Tensor:
    x = torch.tensor(px) * 2 / (w - 1) - 1
    y = torch.tensor(py) * 2 / (h - 1) - 1
    return torch.stack([x, y], 1)


def test_a_bar_drawn_for_two_places_of_one_class_is_split_between_them():
    from fetch_tidy.imagine.networks.separation import split_at_places
    from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_TABLE

    cls = 5
    mask = _bar_mask(cls=cls)
    counter = ComponentCounter()
    assert counter.count(mask.numpy())[0][cls] == 1
    # Two places of the bar's class inside it, and one of the lone box's class on it.
    img = torch.tensor([0, 0, 0])
    klass = torch.tensor([cls, cls, cls + 1]) - SEG_FIRST_OBJECT
    out = split_at_places(mask, img, klass, _to_xy([7.5, 15.5, 27.0], [11.5, 11.5, 11.5]))
    counted = counter.count(out.numpy())[0]
    assert counted[cls] == 2 and counted[cls + 1] == 1
    changed = out != mask
    assert changed.sum() == 8 and bool((out[changed] == SEG_TABLE).all())  # one column of table, the bar's height
    assert changed[0].nonzero()[:, 1].unique().tolist() == [11]  # halfway between the places (x 7.5 and 15.5)
    # One place in the bar, or two places away from it: the bar stays as drawn.
    one = split_at_places(mask, img[:1], klass[:1], _to_xy([7.5], [11.5]))
    far = split_at_places(mask, img[:2], klass[:2], _to_xy([7.5, 7.5], [2.0, 21.0]))
    assert torch.equal(one, mask) and torch.equal(far, mask)
    # The places are in image coordinates: at twice the size the bar is split at twice the column.
    big = mask.repeat_interleave(2, 1).repeat_interleave(2, 2)
    twice = split_at_places(big, img, klass, _to_xy([7.5, 15.5, 27.0], [11.5, 11.5, 11.5]))
    assert counter.count(twice.numpy())[0][cls] == 2


def test_the_arranger_splits_only_blobs_that_hold_several_of_its_places():
    from fetch_tidy.imagine.networks.arranger import Arranger
    from fetch_tidy.scene.catalog import SEG_TABLE

    torch.manual_seed(0)
    arr = Arranger(ngf=4).eval()
    mask = _masks(3, h=32, w=48).argmax(1)
    style = torch.tensor([0, 1])
    found = ComponentCounter().centres(mask.numpy())
    with torch.no_grad():
        logits, placed = arr.draw(mask, style, found)
        assert torch.equal(arr(mask, style, found), logits)
        split = arr.tidy_mask(logits, placed)
        arr.split_instances = False
        drawn = arr.tidy_mask(logits, placed)
        assert torch.equal(drawn, logits.argmax(1))
        assert arr.tidy_mask(logits, placed, (96, 64)).shape == (2, 64, 96)
    assert bool((split[split != drawn] == SEG_TABLE).all())  # only table is ever drawn in


def test_an_objects_scene_features_give_its_centroid_not_the_pixel_it_was_found_at():
    """A heatmap finds an object at a whole pixel; where it stands is the centroid of its pixels."""
    from fetch_tidy.imagine.networks.tokens import instance_features

    mask = np.zeros((20, 30), np.uint8)
    mask[4:8, 10:14] = 5  # centroid (11.5, 5.5)
    mask[12:15, 20:22] = 5  # centroid (20.5, 13)
    got = instance_features(mask, [(5, 11.0, 5.0), (5, 21.0, 13.0)])
    want = [(2 * 11.5 / 29 - 1, 2 * 5.5 / 19 - 1), (2 * 20.5 / 29 - 1, 2 * 13 / 19 - 1)]
    np.testing.assert_allclose(got[:, :2], want, atol=1e-6)
    np.testing.assert_allclose(got[:, 2], [100 * 16 / 600, 100 * 6 / 600], atol=1e-6)
