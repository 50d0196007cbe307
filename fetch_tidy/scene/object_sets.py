"""Choose where object models come from: real YCB meshes or the procedural stand-ins."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError, ObjectSetError
from fetch_tidy.scene.catalog import OBJECT_NAMES, validate_names
from fetch_tidy.scene.compact_set import compact_dir
from fetch_tidy.scene.object_model import ObjectModel
from fetch_tidy.scene.proxy import proxy_model
from fetch_tidy.scene.ycb_folder import YCB_ENV, available_objects, detect_layout, load_ycb_models

log = logging.getLogger(__name__)

OBJECT_SETS = ("auto", "ycb", "proxy")


@dataclass(frozen=True)
class ObjectLibrary:
    """The models of the object classes a scene may hold, and where they came from.

    Attributes:
        kind: ``"ycb"`` or ``"proxy"``: the set in use (``"auto"`` resolved).
        folder: the YCB folder read, or None for the stand-ins.
        layout: the YCB folder's layout (``"mujoco"`` or ``"google_16k"``), or None.
        models: one model per object name, in the order requested.
    """

    kind: str
    folder: Path | None
    layout: str | None
    models: dict[str, ObjectModel]

    def describe(self) -> str:
        """One line naming the set, e.g. ``"ycb (google_16k layout, /data/ycb)"``."""
        if self.kind == "proxy":
            return "proxy (procedural stand-ins)"
        if self.folder is not None and self.folder.resolve() == compact_dir().resolve():
            return f"ycb (the compact copy shipped in the package, {self.folder})"
        return f"ycb ({self.layout} layout, {self.folder})"


def find_ycb_dir(ycb_dir: str | Path | None, env: dict[str, str], cache_dir: Path) -> Path:
    """The YCB folder to use: the argument, else ``$FETCH_TIDY_YCB_DIR``, else a complete download in the
    cache, else the compact copy shipped in the package.

    A download in the cache counts only when it reads as a YCB folder with all ten objects: a failed or
    partial download never shadows the shipped copy.

    Args:
        ycb_dir: folder given by the user, or None.
        env: the process environment (read at the edge and passed in).
        cache_dir: the fetch-tidy cache, where ``fetch-tidy assets ycb`` downloads to.
    """
    if ycb_dir is not None:
        return Path(ycb_dir).expanduser()
    if env.get(YCB_ENV):
        return Path(env[YCB_ENV]).expanduser()
    downloaded = cache_dir / "ycb"
    if downloaded.is_dir():
        try:
            if len(available_objects(downloaded)) == len(OBJECT_NAMES):
                return downloaded
        except ObjectSetError:
            pass
        log.warning("ignoring the incomplete YCB download in %s (fetch-tidy assets ycb completes it)", downloaded)
    return compact_dir()


def load_library(
    object_set: str,
    names: tuple[str, ...],
    ycb_dir: Path | None,
    cache_dir: Path,
    texture_size: int = 1024,
    mesh_faces: int = 2000,
) -> ObjectLibrary:
    """Resolve ``object_set`` and load the models of ``names``.

    ``"auto"`` and ``"ycb"`` use the YCB folder :func:`find_ycb_dir` gives (the
    argument, the environment variable, a complete download, else the compact
    copy shipped in the package); ``"proxy"`` the stand-ins. A folder that is
    given but unusable is an error, never a silent switch to another set.

    Raises:
        ConfigError: unknown ``object_set``, or ``"ycb"`` without a folder.
        ObjectSetError: the folder is missing, malformed or lacks an object.
    """
    names = validate_names(names)
    checks.choice("object_set", object_set, OBJECT_SETS)
    if object_set == "ycb" and ycb_dir is None:
        raise ConfigError(
            f"object_set='ycb' needs a YCB folder: pass ycb_dir=... or set ${YCB_ENV} "
            "(fetch-tidy assets ycb downloads one)"
        )
    if object_set == "proxy" or ycb_dir is None:
        lib = ObjectLibrary("proxy", None, None, {n: proxy_model(n) for n in names})
    else:
        layout = detect_layout(ycb_dir)
        lib = ObjectLibrary(
            "ycb", ycb_dir, layout, load_ycb_models(ycb_dir, names, cache_dir, texture_size, mesh_faces)
        )
    log.info("object set: %s", lib.describe())
    return lib
