"""Faults injected into what a run reads and writes: damaged shards, manifests, weights, checkpoints,
cache entries, benchmark records, downloads; a disk that fills up. Each must be survived: a clear
error naming the file (and what to do), or a clean recovery, with nothing lost."""

from __future__ import annotations

import errno
import functools
import json
import os
import pickle
import shutil
import tarfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.failure_paths import Case
from fetch_tidy.errors import FetchTidyError

TINY = {"object_set": "proxy", "min_objects": 2, "max_objects": 3, "control": "joint", "arm_start": "tucked"}
#: Ways a file is damaged: truncated to half, emptied, overwritten with bytes that are no format.
DAMAGES: dict[str, Callable[[bytes], bytes]] = {
    "truncated": lambda b: b[: len(b) // 2],
    "zero-byte": lambda b: b"",
    "garbage": lambda b: os.urandom(max(64, len(b) // 4)),
}


def named(*words: str) -> Callable[[Any], bool]:
    """A judge: fetch-tidy's own error holding ``words`` (the file's name, what to do)."""
    return lambda o: isinstance(o, FetchTidyError) and all(w in str(o) for w in words)


def cases(work: Path) -> list[Case]:
    """Every fault case, each in a folder of its own under ``work``."""
    return (
        _shards(work)
        + _manifests(work)
        + _weights(work)
        + _checkpoints(work)
        + _caches(work)
        + _benchmarks(work)
        + _downloads(work)
        + _object_folder(work)
        + _disk_full(work)
    )


# ------------------------------------------------------------------------------------ datasets
def _generate(out: Path) -> dict[str, Any]:
    from fetch_tidy.data.generate import GenerateConfig, generate
    from fetch_tidy.envs import FetchTidyEnv

    cfg = GenerateConfig(pairs=6, views=("top",), size=(32, 24), seed=3, shard_size=2)
    return generate(out, cfg, functools.partial(FetchTidyEnv, **TINY), dict(TINY), progress=False)


def _shards(work: Path) -> list[Case]:
    from fetch_tidy.data.dataset import PairDataset
    from fetch_tidy.data.shards import shard_path

    def run(damage: Callable[[Path, Path], None], tag: str) -> Any:
        out = work / f"shard-{tag}"
        _generate(out)
        good = shard_path(out, 1).read_bytes()
        damage(shard_path(out, 1), shard_path(out, 0))
        try:
            PairDataset(out, "all").preload()
            return "read a damaged shard"
        except FetchTidyError as exc:
            _generate(out)  # the rerun the message asks for
            return exc if shard_path(out, 1).read_bytes() == good else "the rerun did not restore the shard"

    damages: dict[str, Callable[[Path, Path], None]] = {
        name: (lambda f, _o, d=d: f.write_bytes(d(f.read_bytes()))) for name, d in DAMAGES.items()
    }
    damages["swapped for another shard"] = lambda f, other: f.write_bytes(other.read_bytes())
    damages["a foreign .npz"] = lambda f, _o: np.savez(f, pictures=np.zeros(3))
    return [
        Case("faults", f"shard {name}", functools.partial(run, d, name.replace(" ", "_")), named("shard-00001.npz"))
        for name, d in damages.items()
    ]


def _manifests(work: Path) -> list[Case]:
    from fetch_tidy.data.dataset import PairDataset

    def run(edit: Callable[[Path], None], tag: str) -> Any:
        out = work / f"manifest-{tag}"
        _generate(out)
        edit(out / "manifest.json")
        return PairDataset(out, "all")

    def field(key: str, value: Any, top: bool = False) -> Callable[[Path], None]:
        def edit(path: Path) -> None:
            m = json.loads(path.read_text())
            (m if top else m["generation"])[key] = value
            path.write_text(json.dumps(m))

        return edit

    edits: dict[str, Callable[[Path], None]] = {
        name: (lambda p, d=d: p.write_bytes(d(p.read_bytes()))) for name, d in DAMAGES.items()
    }
    edits.update(
        {
            "pairs='six'": field("pairs", "six"),
            "views='top'": field("views", "top"),
            "size=[32]": field("size", [32]),
            "shard_size=0": field("shard_size", 0),
            "complete='yes'": field("complete", "yes", top=True),
            "shard_sha256=5": field("shard_sha256", 5, top=True),
            "env=5": field("env", 5, top=True),
        }
    )
    return [
        Case("faults", f"manifest {name}", functools.partial(run, e, str(i)), named("manifest.json"))
        for i, (name, e) in enumerate(edits.items())
    ]


# ------------------------------------------------------------------------------ weights, runs
def _weights(work: Path) -> list[Case]:
    import torch

    from fetch_tidy.imagine.weights import SHIPPED, load_weights

    def run(make: Callable[[Path], None], tag: str) -> Any:
        path = work / f"weights-{tag}" / "segment.pt"
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(SHIPPED / "segment.pt", path)
        make(path)
        return load_weights(path, "segmenter")

    def payload(edit: Callable[[dict[str, Any]], None]) -> Callable[[Path], None]:
        def make(path: Path) -> None:
            p = torch.load(path, weights_only=True)
            edit(p)
            torch.save(p, path)

        return make

    def nan(p: dict[str, Any]) -> None:
        key = next(iter(p["state_dict"]))
        p["state_dict"][key] = p["state_dict"][key].float() * float("nan")

    makes: dict[str, Callable[[Path], None]] = {
        name: (lambda f, d=d: f.write_bytes(d(f.read_bytes()))) for name, d in DAMAGES.items()
    }
    makes.update(
        {
            "JSON text": lambda f: f.write_text('{"kind": "segmenter"}'),
            "a pickled object (code)": lambda f: f.write_bytes(pickle.dumps(functools.partial(print, "ran"))),
            "no kind": payload(lambda p: p.pop("kind")),
            "no kwargs": payload(lambda p: p.pop("kwargs")),
            "a non-tensor state": payload(lambda p: p["state_dict"].update(w=[1.0])),
            "NaN weights": payload(nan),
            "another kind": payload(lambda p: p.update(kind="translator")),
            "another catalogue": payload(lambda p: p.update(classes=["apple"])),
        }
    )
    return [
        Case("faults", f"weights {name}", functools.partial(run, m, str(i)), named("segment.pt"))
        for i, (name, m) in enumerate(makes.items())
    ]


def _checkpoints(work: Path) -> list[Case]:
    from fetch_tidy.imagine.training.stages import trainer_class

    data = work / "train-data"

    def run(damage: Callable[[bytes], bytes], tag: str) -> Any:
        if not data.exists():
            from fetch_tidy.data.generate import GenerateConfig, generate
            from fetch_tidy.envs import FetchTidyEnv

            cfg = GenerateConfig(pairs=10, views=("top",), size=(48, 32), seed=4, shard_size=5)
            generate(data, cfg, functools.partial(FetchTidyEnv, **TINY), dict(TINY), progress=False)
        cls = trainer_class("segment")
        out = work / f"run-{tag}"
        cls(data, out, cls.config_class(steps=1, batch=2, ngf=4)).train(progress=False)
        ckpt = out / "checkpoint.pt"
        ckpt.write_bytes(damage(ckpt.read_bytes()))
        return cls(data, out, cls.config_class(steps=2, batch=2, ngf=4))

    return [
        Case("faults", f"checkpoint {name}", functools.partial(run, d, name), named("checkpoint.pt"))
        for name, d in DAMAGES.items()
    ]


# ------------------------------------------------------------------------------------ caches
def _caches(work: Path) -> list[Case]:
    from fetch_tidy.scene.compact_set import compact_dir

    mesh = next((compact_dir() / "meshes").glob("*.msh"))
    texture = next((compact_dir() / "textures").glob("*.png"))

    def run(kind: str, damage: Callable[[bytes], bytes], tag: str) -> Any:
        from fetch_tidy.scene.asset_cache import downscaled_texture
        from fetch_tidy.scene.decompose import box_parts
        from fetch_tidy.scene.meshes import decimated_mesh, footprint_turn, mesh_bounds

        cache = work / f"cache-{kind}-{tag}"
        make: dict[str, Callable[[], Any]] = {
            "mesh": lambda: decimated_mesh(mesh, 300, cache).read_bytes(),
            "texture": lambda: downscaled_texture(texture, 64, cache).read_bytes(),
            "bounds": lambda: [a.tolist() for a in mesh_bounds(mesh, cache)],
            "footprint": lambda: [float(footprint_turn(mesh, cache, True)[0])],
            "boxes": lambda: box_parts(mesh, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), cache),
        }
        first = make[kind]()
        (entry,) = [p for p in cache.rglob("*") if p.is_file()]
        entry.write_bytes(damage(entry.read_bytes()))
        return "rebuilt" if make[kind]() == first else "a different entry after the rebuild"

    damages = dict(DAMAGES)
    damages["wrong structure"] = lambda _b: b'{"min": 1, "turn": "x"}'
    kinds = {"mesh": ("truncated", "zero-byte", "garbage"), "texture": ("truncated", "zero-byte", "garbage")}
    kinds |= {k: ("truncated", "garbage", "wrong structure") for k in ("bounds", "footprint", "boxes")}
    return [
        Case("faults", f"cache {kind} {d}", functools.partial(run, kind, damages[d], d), lambda o: o == "rebuilt")
        for kind, ds in kinds.items()
        for d in ds
    ]


# ------------------------------------------------------------------------------------ benchmarks
def _benchmarks(work: Path) -> list[Case]:
    from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark

    cfg = BenchmarkConfig(episodes=1, seed=2, objects=(1, 1), object_set="proxy")

    def run(edit: Callable[[Path], None], tag: str, what: str) -> Any:
        out = work / f"bench-{tag}"
        first = run_benchmark(cfg, out, progress=False)["episodes"][0]
        edit(out / what)
        again = run_benchmark(cfg, out, progress=False)["episodes"][0]
        keep = ("success", "placed", "position_error_m", "sim_time_s")
        return "ran again" if all(first[k] == again[k] for k in keep) else "a different episode"

    records: dict[str, Callable[[Path], None]] = {
        "truncated": lambda p: p.write_bytes(p.read_bytes()[:40]),
        "{}": lambda p: p.write_text("{}"),
        "[]": lambda p: p.write_text("[]"),
        "index 'x'": lambda p: p.write_text(json.dumps({**json.loads(p.read_text()), "index": "x"})),
    }
    out = [
        Case("faults", f"episode record {name}", functools.partial(run, e, f"r{i}", "episodes/ep0000.json"), _ran)
        for i, (name, e) in enumerate(records.items())
    ]
    for i, (name, d) in enumerate(DAMAGES.items()):
        call = functools.partial(run, lambda p, d=d: p.write_bytes(d(p.read_bytes())), f"s{i}", "settings.json")
        out.append(Case("faults", f"benchmark settings.json {name}", call, named("settings.json")))
    return out


def _ran(outcome: Any) -> bool:
    return outcome == "ran again"


# ------------------------------------------------------------------------------------ downloads
def _downloads(work: Path) -> list[Case]:
    from fetch_tidy.scene import download

    def mirror(tag: str, build: Callable[[Path, Path], None]) -> str:
        src = _official_object(work / f"dl-src-{tag}")
        m = work / f"dl-mirror-{tag}"
        m.mkdir(parents=True, exist_ok=True)
        build(src / "005_tomato_soup_can", m / "005_tomato_soup_can_google_16k.tgz")
        return m.as_uri()

    def tgz(folder: Path, archive: Path, extra: str | None = None) -> None:
        with tarfile.open(archive, "w:gz") as tar:
            tar.add(folder, arcname="005_tomato_soup_can")
            if extra is not None:
                info = tarfile.TarInfo(extra)
                tar.addfile(info)

    def run(tag: str, build: Callable[[Path, Path], None], before: Callable[[Path, str], None] | None) -> Any:
        out = work / f"dl-out-{tag}"
        url = mirror(tag, build)
        if before is not None:
            before(out, url)
        try:
            download.download_ycb(out, ["005_tomato_soup_can"], base_url=url, force=True)
            return "downloaded"
        except FetchTidyError as exc:
            left = [p.name for p in out.parent.iterdir() if p.name.startswith(".ycb-download")]
            return exc if not left else f"left {left}"

    def truncate(folder: Path, archive: Path) -> None:
        tgz(folder, archive)
        archive.write_bytes(archive.read_bytes()[:200])

    def recorded_then_changed(out: Path, url: str) -> None:
        download.download_ycb(out, ["005_tomato_soup_can"], base_url=url)
        archive = Path(url.removeprefix("file://")) / "005_tomato_soup_can_google_16k.tgz"
        tgz(
            Path(url.removeprefix("file://")).parent / f"dl-src-{out.name.split('-')[-1]}" / "005_tomato_soup_can",
            archive,
            "extra.txt",
        )

    def damaged_record(out: Path, url: str) -> None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "downloads.json").write_text("{")

    def no_texture(folder: Path, archive: Path) -> None:
        (folder / "google_16k" / "texture_map.png").unlink()
        tgz(folder, archive)

    builds: list[tuple[str, Callable[[Path, Path], None], Callable[[Path, str], None] | None]] = [
        ("truncated archive", truncate, None),
        ("changed since recorded", tgz, recorded_then_changed),
        ("downloads.json damaged", tgz, damaged_record),
        ("no texture", no_texture, None),
        ("member outside the folder", lambda f, a: tgz(f, a, "../escape.txt"), None),
        ("missing on the mirror", lambda f, a: None, None),
    ]
    out = [
        Case("faults", f"download {name}", functools.partial(run, str(i), b, pre), named())
        for i, (name, b, pre) in enumerate(builds)
    ]

    def oversize() -> Any:
        limit = download.MAX_ARCHIVE_BYTES
        download.MAX_ARCHIVE_BYTES = 100
        try:
            return run("big", tgz, None)
        finally:
            download.MAX_ARCHIVE_BYTES = limit

    out.append(Case("faults", "download larger than allowed", oversize, named("at most 100")))
    return out


# ------------------------------------------------------------------------------------ YCB folders
def _object_folder(work: Path) -> list[Case]:
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.scene.compact_set import compact_dir

    def run(tag: str, damage: Callable[[Path], None]) -> Any:
        copy = work / f"ycb-{tag}"
        shutil.copytree(compact_dir(), copy)
        damage(copy)
        return FetchTidyEnv(object_set="ycb", ycb_dir=str(copy), cache_dir=str(work / "ycb-cache")).close()

    def cut(kind: str, suffix: str) -> Callable[[Path], None]:
        def damage(folder: Path) -> None:
            f = next((folder / kind).glob(f"*{suffix}"))
            f.write_bytes(f.read_bytes()[:-16])

        return damage

    damages = {
        "a mesh of the compact copy changed": cut("meshes", ".msh"),
        "a texture of the compact copy changed": cut("textures", ".png"),
        "a texture of the compact copy missing": lambda f: next((f / "textures").glob("*.png")).unlink(),
    }
    return [
        Case("faults", name, functools.partial(run, str(i), d), named("objects.json"))
        for i, (name, d) in enumerate(damages.items())
    ]


# ------------------------------------------------------------------------------------ disk full
def _disk_full(work: Path) -> list[Case]:
    def full_at(target: str, call: Callable[[Path], Any], patch: Callable[[], Callable[[], None]]) -> Callable[[], Any]:
        def run() -> Any:
            path = work / "full" / target
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"old")
            undo = patch()
            try:
                call(path)
                return "reported written"
            except OSError as exc:
                whole = path.read_bytes() == b"old" and not [p for p in path.parent.iterdir() if ".part" in p.name]
                return exc if whole and exc.errno == errno.ENOSPC else f"{exc}; old file kept: {whole}"
            finally:
                undo()

        return run

    def no_space_replace() -> Callable[[], None]:
        real = os.replace

        def replace(src: Any, dst: Any) -> None:
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))

        os.replace = replace  # type: ignore[assignment]
        return lambda: setattr(os, "replace", real)

    def torch_full() -> Callable[[], None]:
        import torch

        real = torch.save

        def save(*_a: Any, **_k: Any) -> None:
            raise RuntimeError("PytorchStreamWriter failed writing file data/0: file write failed")

        torch.save = save
        from fetch_tidy import atomic

        real_usage = atomic.shutil.disk_usage
        atomic.shutil.disk_usage = lambda _p: type("U", (), {"free": 0})()  # type: ignore[assignment]

        def undo() -> None:
            torch.save = real
            atomic.shutil.disk_usage = real_usage  # type: ignore[assignment]

        return undo

    def ffmpeg_quits() -> Callable[[], None]:
        from fetch_tidy import atomic, video

        real, real_usage = video.imageio.get_writer, atomic.shutil.disk_usage

        class Quitter:
            def __init__(self, path: str, **kw: Any) -> None:
                self.inner, self.path = real(path, **kw), path

            def append_data(self, frame: Any) -> None:
                self.inner.append_data(frame)

            def close(self) -> None:
                self.inner.close()
                data = Path(self.path).read_bytes()
                Path(self.path).write_bytes(data[: len(data) // 3])

        video.imageio.get_writer = Quitter
        atomic.shutil.disk_usage = lambda _p: type("U", (), {"free": 0})()  # type: ignore[assignment]

        def undo() -> None:
            video.imageio.get_writer = real
            atomic.shutil.disk_usage = real_usage  # type: ignore[assignment]

        return undo

    from fetch_tidy import atomic
    from fetch_tidy.video import write_mp4

    frames = [np.zeros((32, 32, 3), np.uint8)] * 4
    writes: list[tuple[str, str, Callable[[Path], Any], Callable[[], Callable[[], None]]]] = [
        ("weights", "w.pt", lambda p: atomic.write_torch(p, {"a": 1}), torch_full),
        ("video", "v.mp4", lambda p: write_mp4(frames, p, 10), ffmpeg_quits),
        ("JSON", "r.json", lambda p: atomic.write_json(p, {"a": 1}), no_space_replace),
        ("image", "i.png", lambda p: atomic.write_image(p, frames[0]), no_space_replace),
        (
            "shard",
            "s.npz",
            lambda p: __import__("fetch_tidy.data.shards", fromlist=["x"]).write_shard(p.parent, 7, {"rgb": frames[0]}),
            no_space_replace,
        ),
    ]
    return [
        Case("faults", f"disk full writing {what}", full_at(target, call, patch), lambda o: isinstance(o, OSError))
        for what, target, call, patch in writes
    ]


def _official_object(root: Path, name: str = "005_tomato_soup_can") -> Path:
    """A tiny object laid out as the official YCB download (``NAME/google_16k/``: a box mesh and a texture)."""
    import cv2

    base = root / name / "google_16k"
    base.mkdir(parents=True, exist_ok=True)
    v = [(x, y, z) for z in (0.0, 0.1) for y in (-0.03, 0.03) for x in (-0.03, 0.03)]
    faces = [(1, 2, 4), (1, 4, 3), (5, 7, 8), (5, 8, 6), (1, 5, 6), (1, 6, 2), (3, 4, 8), (3, 8, 7), (1, 3, 7)]
    faces += [(1, 7, 5), (2, 6, 8), (2, 8, 4)]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + ["vt 0 0", "vt 1 0", "vt 1 1"]
    lines += [f"f {a}/1 {b}/2 {c}/3" for a, b, c in faces]
    (base / "textured.obj").write_text("\n".join(lines) + "\n")
    cv2.imwrite(str(base / "texture_map.png"), np.full((16, 16, 3), 128, np.uint8))
    return root
