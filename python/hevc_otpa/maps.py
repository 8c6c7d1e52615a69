"""Maps: the MovingAI street benchmark (real city maps with optimal lengths)
and a seeded generator of sparse / moderate / dense maps.

Generated-map obstacle model (``random_map``): obstacles are axis-aligned
rectangles and discs with random centres and sizes between 2% and 12% of the
map side, drawn until the occupied fraction reaches the density's target
fill — sparse 10%, moderate 20%, dense 30% — with a one-cell free border
kept clear so queries can use the whole map. The same seed gives the same map.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "FILL",
    "Scenario",
    "data_dir",
    "load_movingai",
    "load_scen",
    "random_map",
    "random_queries",
    "street_map",
    "street_maps",
]

_BLOCKED = frozenset("@OTW")
_FREE = frozenset(".GS")

#: target occupied fraction per density
FILL = {"sparse": 0.10, "moderate": 0.20, "dense": 0.30}


def data_dir() -> Path:
    """Directory holding ``movingai-street/``.

    ``$HEVC_OTPA_DATA`` if set, else the repository's ``data/`` (for a source
    checkout), else the package's bundled ``data/`` (one demo map)."""
    env = os.environ.get("HEVC_OTPA_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    repo = here.parent.parent / "data"
    if (repo / "movingai-street").is_dir():
        return repo
    return here / "data"


def load_movingai(path) -> np.ndarray:
    """Read a MovingAI ``.map`` file → (width, height) bool, ``occ[x, y]``
    for column x and row y."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise InvalidInputError(f"cannot read map file {str(path)!r}: {e}") from None
    header = {}
    k = 0
    while k < len(lines) and lines[k].strip() != "map":
        parts = lines[k].split()
        if len(parts) == 2:
            header[parts[0]] = parts[1]
        k += 1
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InvalidInputError(f"{path}: not a MovingAI map (missing height/width)") from None
    rows = lines[k + 1 : k + 1 + h]
    if len(rows) != h or any(len(r) < w for r in rows):
        raise InvalidInputError(f"{path}: expected {h} rows of {w} characters")
    grid = np.array([list(r[:w]) for r in rows])
    bad = set(np.unique(grid)) - _BLOCKED - _FREE
    if bad:
        raise InvalidInputError(f"{path}: unknown map characters {sorted(bad)}")
    occ = np.isin(grid, list(_BLOCKED))  # (rows=y, cols=x)
    return np.ascontiguousarray(occ.T)


@dataclass(frozen=True)
class Scenario:
    """One MovingAI query: cells (x, y) and the optimal 8-connected length (cells)."""

    bucket: int
    map: str
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float


def load_scen(path) -> list[Scenario]:
    """Read a MovingAI ``.scen`` file."""
    out = []
    for line in Path(path).read_text().splitlines()[1:]:
        f = line.split("\t")
        if len(f) < 9:
            continue
        out.append(
            Scenario(int(f[0]), f[1], (int(f[4]), int(f[5])), (int(f[6]), int(f[7])), float(f[8]))
        )
    return out


def street_maps(size: int = 256) -> list[Path]:
    """Paths of the bundled street maps of a size (256 or 512), sorted."""
    d = data_dir() / "movingai-street" / str(size)
    return sorted(d.glob("*.map"))


def street_map(name: str, size: int | None = None) -> tuple[Path, Path]:
    """(map path, scen path) of a street map, e.g. ``street_map("Berlin_0_256")``."""
    if size is None:
        size = int(name.rsplit("_", 1)[-1])
    m = data_dir() / "movingai-street" / str(size) / f"{name}.map"
    if not m.exists():
        raise InvalidInputError(f"street map {name!r} not found under {data_dir()}")
    return m, m.with_name(m.name + ".scen")


def random_map(density: str = "moderate", shape=(128, 128), seed: int = 0) -> np.ndarray:
    """A seeded random obstacle map → bool array of ``shape`` (2D or 3D).

    See the module docstring for the obstacle model. ``density`` is one of
    ``"sparse"``, ``"moderate"``, ``"dense"``.
    """
    if density not in FILL:
        raise InvalidInputError(f"density must be one of {sorted(FILL)}, got {density!r}")
    shape = tuple(int(s) for s in shape)
    if len(shape) not in (2, 3) or min(shape) < 8:
        raise InvalidInputError(f"shape must be 2D or 3D with every side >= 8, got {shape}")
    rng = np.random.default_rng(seed)
    occ = np.zeros(shape, dtype=bool)
    side = min(shape)
    axes = np.ogrid[tuple(slice(0, n) for n in shape)]
    target = FILL[density] * occ.size
    while occ.sum() < target:
        centre = rng.uniform(0, shape)
        size = rng.uniform(0.02, 0.12, size=len(shape)) * side
        if rng.random() < 0.5:  # box
            lo = np.floor(centre - size / 2).astype(int)
            hi = np.ceil(centre + size / 2).astype(int)
            sl = tuple(slice(max(0, a), max(0, b)) for a, b in zip(lo, hi, strict=True))
            occ[sl] = True
        else:  # disc / ball
            r = size.mean() / 2
            d2 = sum(((ax + 0.5) - c) ** 2 for ax, c in zip(axes, centre, strict=True))
            occ |= d2 <= r * r
    border = tuple(slice(1, n - 1) for n in shape)
    keep = np.zeros_like(occ)
    keep[border] = occ[border]
    return keep


def random_queries(grid, n: int, clearance: float = 0.0, seed: int = 0, min_dist: float = 0.25):
    """``n`` seeded (start, goal) pairs of cell centres with D ≥ ``clearance``.

    Both ends of a pair lie in the same 4-connected component of the cells
    whose centre has D ≥ clearance, at least ``min_dist`` × the map diagonal
    apart (relaxed if the component is small). Returns (starts, goals), each
    (n, d) float64 world metres. Connectivity of the component does not
    guarantee a Δ-safe path exists; planners may still report ``NoPathError``.
    """
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    d = grid.distance_field()
    ok = (~np.asarray(grid.occupied)) & (d >= clearance) & (d > 0)
    labels, _ = ndimage.label(ok)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    if sizes.max() < 2:
        raise InvalidInputError(f"no two cells with clearance >= {clearance} m are connected")
    cells = np.argwhere(labels > 0)
    weights = sizes[labels[tuple(cells.T)]].astype(np.float64)
    weights /= weights.sum()
    diag = np.linalg.norm(np.asarray(grid.shape)) * grid.resolution
    starts, goals = [], []
    while len(starts) < n:
        a = cells[rng.choice(len(cells), p=weights)]
        lab = labels[tuple(a)]
        same = np.argwhere(labels == lab)
        for _ in range(20):
            b = same[rng.integers(len(same))]
            if np.linalg.norm((b - a) * grid.resolution) >= min_dist * diag:
                break
        if np.array_equal(a, b):
            continue
        starts.append(grid.cell_to_world(a)[0])
        goals.append(grid.cell_to_world(b)[0])
    return np.array(starts), np.array(goals)
