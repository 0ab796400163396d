"""Maps with kinds of ground (docs/protocol.md, Terrain): what lies where, read from a file a person can paint.

A terrain map says which kind of ground each cell is, never what a kind costs: that is the world's
(`steerable.maps.world`), which only the environment reads. Three files are read (`read_terrain`):

- a Moving AI ``.map``: ``@`` ``O`` ``T`` are walls; ``.`` and ``G`` are ground (one kind, labelled ``.``);
  every other letter is a kind of its own (``S`` swamp and ``W`` water as the format names them, and any letter
  a world names). Without a world the benchmark's own rules stand (`GridMap.from_file`: ``W`` is blocked);
- our ASCII rows: ``#`` (and ``@`` ``O`` ``T``) are walls, ``.`` ground, ``S`` and ``G`` the start and the goal on
  ground, every other letter a kind;
- a PNG image, one pixel a cell: pure black is a wall, every other colour a kind, labelled ``#rrggbb``.

``kinds``: the letters a world names. In a world every letter it names is a kind of ground, ``S`` and ``G``
included: where the world names ``S``, ASCII rows' ``S`` cells are of that kind (the start is given apart), and
a Moving AI map's ``G`` is its kind rather than ground. Without them, the rules above stand.

`paint_terrain` paints kinds on a map's free cells by smooth random fields, and `write_terrain` writes a
painted map as a Moving AI ``.map`` (`steerable maps terrain`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from steerable.errors import InputError
from steerable.files import read_text_file, write_text_atomic
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.movingai import is_movingai_map
from steerable.maps.wallset import WallSet

GROUND = "."
WALL_LETTERS = "@OT"
"""Walls in every text map (the Moving AI format's out-of-bounds and trees); ``#`` is one too in ASCII rows."""

LETTER_COLOURS: dict[str, tuple[int, int, int]] = {
    ".": (226, 218, 190),  # ground: pale sand
    "S": (126, 140, 78),  # swamp: olive
    "W": (74, 128, 196),  # water: blue
    "F": (64, 142, 70),  # forest: green
    "R": (150, 132, 118),  # rock: grey-brown
    "M": (120, 84, 56),  # mud: brown
}
"""How a letter's cells are drawn; any other letter gets a colour of its own from its code (`letter_colour`)."""

WALL_COLOUR = (0, 0, 0)


def letter_colour(letter: str) -> tuple[int, int, int]:
    """The colour a letter's cells are drawn in: `LETTER_COLOURS`, else one made from its code."""
    if letter in LETTER_COLOURS:
        return LETTER_COLOURS[letter]
    code = ord(letter)
    return (60 + (code * 67) % 170, 60 + (code * 131) % 170, 60 + (code * 29) % 170)


def is_colour_label(label: str) -> bool:
    """Whether a kind's label is a colour ``#rrggbb`` (a PNG map's) rather than a letter."""
    return len(label) == 7 and label.startswith("#")


@dataclass(frozen=True, eq=False)
class TerrainMap:
    """A map's walls and the kind of ground of every other cell.

    ``kinds[y, x]`` indexes ``labels`` (-1 on a wall); ``colours`` is what each cell looks like (a PNG's pixels,
    or each letter's colour): what an agent that reads appearance sees."""

    grid_map: GridMap
    kinds: np.ndarray
    """(height, width) int32: the index in `labels` of each cell's kind, -1 on a wall."""
    labels: tuple[str, ...]
    """Each kind: a letter, or a colour ``#rrggbb``."""
    colours: np.ndarray
    """(height, width, 3) uint8: each cell's colour (black on walls)."""
    source: str
    """The file it was read from (what error lines name)."""

    def __post_init__(self) -> None:
        for array in (self.kinds, self.colours):
            array.setflags(write=False)

    @property
    def width(self) -> int:
        return self.grid_map.width

    @property
    def height(self) -> int:
        return self.grid_map.height

    @property
    def passable(self) -> np.ndarray:
        """(height, width) bool: True where a cell is ground of some kind."""
        return ~self.grid_map.wall_mask

    def label_at(self, pos: Pos) -> str:
        """The kind of the cell ``pos`` (refused on a wall or off the map)."""
        if not self.grid_map.is_free(pos):
            raise InputError(f"{list(pos)} is off the map or on a wall")
        return self.labels[int(self.kinds[pos[1], pos[0]])]

    def first_cell(self, kind: int) -> Pos:
        """The first cell (row by row) of kind number ``kind``: where an error about the kind points."""
        y, x = np.argwhere(self.kinds == kind)[0]
        return int(x), int(y)

    @cached_property
    def counts(self) -> np.ndarray:
        """(len(labels),) int64: how many cells each kind has."""
        return np.bincount(self.kinds[self.kinds >= 0], minlength=len(self.labels))

    def with_marks(self, start: Pos | None, target: Pos | None) -> TerrainMap:
        """The same terrain with another start and target."""
        grid_map = GridMap(self.width, self.height, self.grid_map.walls, start, target)
        return TerrainMap(grid_map, self.kinds, self.labels, self.colours, self.source)

    def describe(self) -> str:
        kinds = ", ".join(f"{label} {count}" for label, count in zip(self.labels, self.counts, strict=True))
        return f"{self.width}x{self.height} terrain map ({kinds} cells)"


MARKS = "SG"
"""The letters ASCII rows read as the start and the goal, unless a world names them (`read_terrain`)."""


def read_terrain(source: str | Path | TerrainMap, *, kinds: Iterable[str] = ()) -> TerrainMap:
    """A terrain map from a Moving AI ``.map``, ASCII rows or a PNG (see the module's docstring); ``source``
    itself if it is one already. ``kinds``: the letters a world names (``S`` or ``G`` among them are read as
    kinds). Every error is one `InputError` line naming the file."""
    if isinstance(source, TerrainMap):
        return source
    named = set(kinds)
    path = Path(source)
    if path.suffix.lower() == ".png":
        return _read_png(path)
    text = read_text_file(path, "map file")
    if is_movingai_map(text):
        return _from_letters(_movingai_rows(text, path, "G" in named), path, walls=WALL_LETTERS, marks="")
    rows = [line.rstrip("\r") for line in text.strip("\n").split("\n")]
    marks = "".join(m for m in MARKS if m not in named)
    return _from_letters(rows, path, walls=WALL_LETTERS + "#", marks=marks)


def kinds_of_marks(terrain: TerrainMap) -> list[str]:
    """The letters of `MARKS` that ``terrain`` holds as kinds: what reading its file again needs as ``kinds``
    to read it the same way (a run keeps them beside its copy of the map)."""
    return [m for m in MARKS if m in terrain.labels]


def _movingai_rows(text: str, path: Path, g_is_kind: bool = False) -> list[str]:
    """The rows of a Moving AI map (its header checked as `steerable.maps.movingai` does), ``G`` read as ground
    (unless ``g_is_kind``: a world names it)."""
    lines = [line.removesuffix("\r") for line in text.removeprefix("\ufeff").strip().split("\n")]
    header = [line.split() for line in lines[:4]]
    try:
        height, width = int(header[1][1]), int(header[2][1])
        ok = header[0] == ["type", "octile"] and header[1][0] == "height" and header[2][0] == "width"
        ok = ok and header[3] == ["map"] and height > 0 and width > 0
    except (IndexError, ValueError):
        ok = False
    if not ok:
        raise InputError(f"{path}: not a Moving AI map header (type octile, height H, width W, map)")
    rows = lines[4:]
    if len(rows) != height:
        raise InputError(f"{path}: the map has {len(rows)} rows, the header's height is {height}")
    return rows if g_is_kind else [row.replace("G", GROUND) for row in rows]


def _from_letters(rows: list[str], path: Path, *, walls: str, marks: str) -> TerrainMap:
    if not rows or not rows[0]:
        raise InputError(f"{path}: a map is a non-empty list of equally long rows")
    width = len(rows[0])
    for y, row in enumerate(rows):
        if len(row) != width:
            raise InputError(f"{path}: row {y} has {len(row)} cells, row 0 has {width}")
    codes = np.frombuffer("".join(rows).encode("ascii", errors="replace"), dtype=np.uint8)
    codes = codes.reshape(len(rows), width).copy()
    bad = np.flatnonzero((codes <= 32) | (codes >= 127) | (codes == ord("?")))
    if bad.size:
        y, x = divmod(int(bad[0]), width)
        raise InputError(f"{path}: {rows[y][x]!r} at [{x}, {y}] is not a map letter")
    marked: dict[str, Pos | None] = {"S": None, "G": None}
    for char in marks:
        found = np.argwhere(codes == ord(char))
        if len(found) > 1:
            mark = "start" if char == "S" else "goal"
            raise InputError(
                f"{path}: a map has at most one {char} (the {mark}), found {len(found)}; in a world that names "
                f"{char}, its cells are that kind of ground"
            )
        if len(found):
            marked[char] = (int(found[0][1]), int(found[0][0]))
            codes[found[0][0], found[0][1]] = ord(GROUND)
    wall_mask = np.isin(codes, np.frombuffer(walls.encode(), dtype=np.uint8))
    letters = sorted({chr(c) for c in np.unique(codes[~wall_mask])}, key=lambda c: (c != GROUND, c))
    lookup = np.full(256, -1, dtype=np.int32)
    for index, letter in enumerate(letters):
        lookup[ord(letter)] = index
    kinds = lookup[codes]
    palette = np.array([letter_colour(letter) for letter in letters] + [WALL_COLOUR], dtype=np.uint8)
    colours = palette[np.where(kinds >= 0, kinds, len(letters))]
    grid_map = GridMap(width, len(rows), WallSet(wall_mask), marked["S"], marked["G"])
    return TerrainMap(grid_map, kinds, tuple(letters), colours, str(path))


def _read_png(path: Path) -> TerrainMap:
    from PIL import Image, UnidentifiedImageError  # Pillow comes with matplotlib

    try:
        with Image.open(path) as image:
            pixels = np.asarray(image.convert("RGB"), dtype=np.uint8)
    except FileNotFoundError:
        raise InputError(f"{path}: no such map file") from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise InputError(f"{path}: not a readable PNG image ({str(err).splitlines()[0][:60]})") from None
    return terrain_of_colours(pixels, str(path))


def terrain_of_colours(pixels: np.ndarray, source: str) -> TerrainMap:
    """A terrain map of an image (height, width, 3) uint8: pure black a wall, every other colour a kind."""
    packed = (pixels[..., 0].astype(np.int64) << 16) | (pixels[..., 1].astype(np.int64) << 8) | pixels[..., 2]
    wall_mask = packed == 0
    values, inverse = np.unique(packed[~wall_mask], return_inverse=True)
    kinds = np.full(packed.shape, -1, dtype=np.int32)
    kinds[~wall_mask] = inverse.astype(np.int32)
    labels = tuple(f"#{int(v):06x}" for v in values)
    height, width = packed.shape
    grid_map = GridMap(width, height, WallSet(wall_mask))
    return TerrainMap(grid_map, kinds, labels, np.ascontiguousarray(pixels), source)


def read_cost_array(path: str | Path) -> np.ndarray:
    """A per-cell cost grid (height, width) float64 from a ``.npy`` array, or from a greyscale PNG (each
    pixel's grey level 1 to 255 its cost, 0 a wall: inf). One `InputError` line for anything else."""
    path = Path(path)
    if path.suffix.lower() == ".png":
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(path) as image:
                grey = np.asarray(image.convert("L"), dtype=np.float64)
        except FileNotFoundError:
            raise InputError(f"{path}: no such weights file") from None
        except (UnidentifiedImageError, OSError, ValueError) as err:
            raise InputError(f"{path}: not a readable PNG image ({str(err).splitlines()[0][:60]})") from None
        return np.where(grey > 0, grey, np.inf)
    try:
        grid = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"{path}: no such cost grid") from None
    except (ValueError, OSError) as err:
        raise InputError(f"{path}: not a .npy array ({str(err).splitlines()[0][:60]})") from None
    if grid.ndim != 2 or not np.issubdtype(grid.dtype, np.number):
        raise InputError(f"{path}: a cost grid is a (height, width) array of numbers, got shape {grid.shape}")
    return grid.astype(np.float64)


def write_terrain(path: str | Path, letters: np.ndarray) -> Path:
    """Write a (height, width) array of single letters as a Moving AI ``.map`` (walls as ``@``)."""
    height, width = letters.shape
    rows = ["".join(row) for row in letters.tolist()]
    return write_text_atomic(path, f"type octile\nheight {height}\nwidth {width}\nmap\n" + "\n".join(rows) + "\n")


def smooth_field(rng: np.random.Generator, height: int, width: int, scale: float) -> np.ndarray:
    """Random values (height, width) in [0, 1], smooth over about ``scale`` cells (white noise blurred by a
    Gaussian in Fourier space), ranked so that every level is as common as any other."""
    noise = rng.standard_normal((height, width))
    fy = np.fft.fftfreq(height)[:, None]
    fx = np.fft.fftfreq(width)[None, :]
    blurred = np.fft.ifft2(np.fft.fft2(noise) * np.exp(-2 * (np.pi * scale) ** 2 * (fx**2 + fy**2))).real
    ranks = np.argsort(np.argsort(blurred, axis=None)).reshape(height, width)
    return ranks / max(ranks.size - 1, 1)


def paint_terrain(grid_map: GridMap, seed: int) -> np.ndarray:
    """Kinds of ground painted on ``grid_map``'s free cells, as letters (height, width) (walls ``@``).

    Two smooth random fields decide: where the first is low lie lakes (``W``) with swamps (``S``) at their
    edges; where the second is high, rock (``R``), then forest (``F``); the rest is ground (``.``). Shares, of the
    free cells: water about 10%, swamp 10%, rock 12%, forest 20%, ground the rest; features are about a tenth
    of the map's side across."""
    rng = np.random.default_rng(seed)
    height, width = grid_map.height, grid_map.width
    scale = max(2.0, min(height, width) / 14)
    wet = smooth_field(rng, height, width, scale)
    high = smooth_field(rng, height, width, scale * 1.3)
    letters = np.full((height, width), GROUND, dtype="<U1")
    letters[high > 0.68] = "F"
    letters[high > 0.88] = "R"
    letters[wet < 0.20] = "S"
    letters[wet < 0.10] = "W"
    letters[grid_map.wall_mask] = "@"
    return letters
