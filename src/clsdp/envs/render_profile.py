"""Render profiles for the Panda arm: `stock` meshes or `fast` decimated visual meshes.

The stock Panda visual meshes hold about 135k triangles and dominate CPU (lavapipe) render time.
The fast profile decimates every visual sub-mesh with fast-simplification, keeps its material
colour, writes the result once under the user's cache dir, and loads a copy of ManiSkill's
`panda_v2.urdf` whose <visual> meshes point at the decimated files. Collision meshes, joints,
inertias and the agent uid (`panda`) are untouched, so physics, controllers and action keys are
identical in both profiles.

Reads: ManiSkill's packaged Panda assets. Writes: ``$XDG_CACHE_HOME/clsdp/panda_fast_<hash>/``.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Literal

import fast_simplification
import numpy as np
import trimesh
from mani_skill import PACKAGE_ASSET_DIR
from mani_skill.agents.robots.panda.panda import Panda

from clsdp.provenance import PROGRAM

RenderProfile = Literal["fast", "stock"]
RENDER_PROFILES: tuple[str, ...] = ("fast", "stock")

STOCK_URDF = Path(PACKAGE_ASSET_DIR) / "robots/panda/panda_v2.urdf"
FAST_MESH_REDUCTION = 0.9
"""Fraction of triangles removed from every visual sub-mesh (135k -> about 14k for the arm)."""
_MIN_FACES_TO_DECIMATE = 200
_CACHE_FORMAT_VERSION = "3"


def cache_dir() -> Path:
    """Root of clsdp's on-disk cache (``$XDG_CACHE_HOME/clsdp`` or ``~/.cache/clsdp``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / PROGRAM


def count_visual_triangles(urdf_path: Path) -> int:
    """Total triangles of the visual meshes referenced by `urdf_path`."""
    total = 0
    for mesh_file in _visual_mesh_files(urdf_path.read_text()):
        scene = trimesh.load(urdf_path.parent / mesh_file, force="scene")
        total += sum(len(g.faces) for g in scene.geometry.values())
    return total


def fast_panda_urdf(reduction: float = FAST_MESH_REDUCTION) -> Path:
    """Path of the fast-profile Panda URDF, building the decimated meshes on first use."""
    key = hashlib.sha256(f"{_CACHE_FORMAT_VERSION}:{reduction}:{STOCK_URDF.stat().st_size}".encode())
    target = cache_dir() / f"panda_fast_{key.hexdigest()[:12]}"
    urdf = target / "panda_v2_fast.urdf"
    if urdf.exists():
        return urdf
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".panda_fast_", dir=target.parent))
    try:
        _build_fast_assets(staging, reduction)
        try:
            os.rename(staging, target)
        except OSError:  # another process finished first; its copy is identical
            shutil.rmtree(staging, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return urdf


def _visual_mesh_files(urdf_text: str) -> list[str]:
    visuals = re.findall(r"<visual>.*?</visual>", urdf_text, flags=re.S)
    files = [m for v in visuals for m in re.findall(r'<mesh filename="([^"]+)"', v)]
    return sorted(set(files))


def _build_fast_assets(out_dir: Path, reduction: float) -> None:
    text = STOCK_URDF.read_text()
    for mesh_file in _visual_mesh_files(text):
        decimated = out_dir / "visual" / Path(mesh_file).name
        decimated.parent.mkdir(parents=True, exist_ok=True)
        _decimate_scene(STOCK_URDF.parent / mesh_file, decimated, reduction)
    # Visual meshes -> decimated copies; every other relative mesh path -> the stock asset.
    text = re.sub(
        r"(<visual>.*?</visual>)",
        lambda m: re.sub(r'filename="[^"]*/([^"/]+)"', r'filename="visual/\1"', m.group(1)),
        text,
        flags=re.S,
    )
    text = re.sub(
        r'filename="(franka_description/[^"]+)"',
        lambda m: f'filename="{STOCK_URDF.parent / m.group(1)}"',
        text,
    )
    (out_dir / "panda_v2_fast.urdf").write_text(text)
    # SAPIEN reads self-collision exclusions from the .srdf next to the .urdf.
    shutil.copy(STOCK_URDF.with_suffix(".srdf"), out_dir / "panda_v2_fast.srdf")


def _decimate_scene(source: Path, target: Path, reduction: float) -> None:
    """Decimate each sub-mesh of a glTF scene, keeping its material and node transform."""
    scene = trimesh.load(source, force="scene")
    for name, geometry in list(scene.geometry.items()):
        if len(geometry.faces) < _MIN_FACES_TO_DECIMATE:
            continue
        # glTF stores flat-shaded (unshared) vertices; merge them so that quadric decimation
        # sees a connected surface instead of 3 loose vertices per triangle.
        merged = trimesh.Trimesh(geometry.vertices, geometry.faces, process=True)
        points, faces = fast_simplification.simplify(
            np.asarray(merged.vertices, dtype=np.float32),
            np.asarray(merged.faces, dtype=np.int32),
            target_reduction=reduction,
        )
        material = getattr(geometry.visual, "material", None)
        simplified = trimesh.Trimesh(points, faces, process=False)
        if material is not None:
            simplified.visual = trimesh.visual.TextureVisuals(material=material)
        scene.geometry[name] = simplified
    scene.export(target)


class FastPanda(Panda):
    """ManiSkill's Panda with decimated visual meshes (same uid, physics and controllers)."""

    urdf_path = None  # set lazily by `panda_agent_class`, so importing this module builds nothing


def panda_agent_class(profile: RenderProfile) -> type[Panda]:
    """The Panda agent class for a render profile."""
    if profile == "stock":
        return Panda
    if profile == "fast":
        if FastPanda.urdf_path is None:
            FastPanda.urdf_path = str(fast_panda_urdf())
        return FastPanda
    raise ValueError(f"render_profile must be one of {RENDER_PROFILES}, got {profile!r}")
