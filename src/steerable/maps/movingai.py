"""The Moving AI grid benchmark's formats (N. Sturtevant, IEEE TCIAIG 2012): ``.map`` files and ``.scen`` queries.

A ``.map`` is four header lines (``type octile``, ``height H``, ``width W``, ``map``), then H rows of W characters:
``.`` ``G`` (ground) and ``S`` (swamp) are passable; ``@`` ``O`` (out of bounds), ``T`` (trees) and ``W`` (water)
are not. ``G`` and ``S`` are terrain here, never a start or a goal. `GridMap.from_file` reads these files beside
our ASCII rows; this module parses them into a `MapLayout` (it sits below `steerable.maps.grid_map`, which imports it).

A ``.scen`` is a line ``version 1`` (or ``version 1.0``), then one query a line: bucket, map name, map width, map
height, start x, start y, goal x, goal y, optimal length (8 moves, diagonal sqrt 2, no corner cutting). Fields are
tab-separated (most files, 8 decimals) or separated by spaces (the Baldur's Gate and Warcraft III files, 2
decimals); hog2's ``NAME.map.scen`` files write the length to 6 significant digits. Every error is one
`InputError` line naming the file and line.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path, PurePosixPath
from typing import NamedTuple, Protocol

import numpy as np

from steerable.errors import InputError
from steerable.files import read_text_file
from steerable.maps.wallset import Pos, WallSet

"""``(x, y)``: x the column, y the row, (0, 0) the top left (as `steerable.maps.grid_map.Pos`)."""

PASSABLE_CHARS = ".GS"
BLOCKED_CHARS = "@OTW"

SCEN_VERSIONS = ("1", "1.0")

OPTIMAL_TOLERANCE = 1e-4
"""The least tolerance on an optimal length: what the 8-decimal files are compared to."""

_UNKNOWN, _PASSABLE, _BLOCKED = 0, 1, 2
_KIND = np.zeros(256, dtype=np.uint8)
_KIND[np.frombuffer(PASSABLE_CHARS.encode(), dtype=np.uint8)] = _PASSABLE
_KIND[np.frombuffer(BLOCKED_CHARS.encode(), dtype=np.uint8)] = _BLOCKED

_MAP_START = re.compile(r"\A\ufeff?\s*type\s")
_LENGTH = re.compile(r"[0-9]+(?:\.[0-9]*)?")


class MapLayout(NamedTuple):
    """A map's size and blocked cells; `GridMap.from_file` turns it into a `GridMap`."""

    width: int
    height: int
    walls: WallSet
    """The blocked cells, held as their (height, width) mask."""

    def is_free(self, pos: Pos) -> bool:
        """On the map and passable."""
        return 0 <= pos[0] < self.width and 0 <= pos[1] < self.height and pos not in self.walls


class Layout(Protocol):
    """What `check_queries_fit` reads of a map: a `GridMap` or a `MapLayout`."""

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    def is_free(self, pos: Pos) -> bool: ...


def _is_count(text: str) -> bool:
    """Whether ``text`` is a whole number >= 0 in ASCII digits."""
    return text.isascii() and text.isdigit()


def is_movingai_map(text: str) -> bool:
    """Whether ``text`` is a Moving AI map: it starts with ``type`` (after an optional BOM and whitespace).

    Our ASCII maps cannot start so: ``t`` is not one of their characters.
    """
    return _MAP_START.match(text) is not None


def parse_map(text: str, *, source: str | Path) -> MapLayout:
    """Parse the text of a ``.map`` file; ``source`` (the file) starts every error line.

    CR before LF is accepted anywhere, as are blank lines before the header and after the rows. The walls are
    found with numpy, so that orz900d (1491 x 656) reads in a fraction of a second.
    """
    lines = text.removeprefix("\ufeff").split("\n")
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    header = [line.strip() for line in lines[first : first + 4]]

    def refuse(index: int, message: str) -> InputError:
        return InputError(f"{source}: line {index + 1}: {message}")

    expected = ("type octile", "height H", "width W", "map")
    for offset, want in enumerate(expected):
        got = header[offset] if offset < len(header) else None
        if got is None:
            raise refuse(min(first + offset, len(lines) - 1), f"the file ends before its header line {want!r}")
        words = got.split()
        if want in ("type octile", "map"):
            ok = words == want.split()
        else:
            ok = len(words) == 2 and words[0] == want.split()[0] and _is_count(words[1]) and int(words[1]) > 0
        if not ok:
            raise refuse(first + offset, f"expected {want!r} (a Moving AI map header), got {got[:40]!r}")
    height, width = int(header[1].split()[1]), int(header[2].split()[1])

    body = first + 4
    rows = [line.removesuffix("\r") for line in lines[body:]]
    while rows and not rows[-1].strip():
        rows.pop()
    for y, row in enumerate(rows[:height]):
        if len(row) != width:
            raise refuse(body + y, f"row {y} has {len(row)} cells, the header's width is {width}")
    if len(rows) > height:
        raise refuse(body + height, f"row {height} is past the header's height {height}")
    if len(rows) < height:
        raise refuse(body + len(rows), f"the map ends after {len(rows)} rows, the header's height is {height}")

    # One byte per cell: a character outside ASCII becomes "?", which is not a map character either.
    codes = np.frombuffer("".join(rows).encode("ascii", errors="replace"), dtype=np.uint8).reshape(height, width)
    kinds = _KIND[codes]
    unknown = np.flatnonzero(kinds == _UNKNOWN)
    if unknown.size:
        y, x = divmod(int(unknown[0]), width)
        raise refuse(
            body + y,
            f"{rows[y][x]!r} at column {x} is not a map character (passable {PASSABLE_CHARS}, blocked {BLOCKED_CHARS})",
        )
    return MapLayout(width, height, WallSet(kinds == _BLOCKED))


class Query(NamedTuple):
    """One line of a ``.scen`` file."""

    bucket: int
    map_name: str
    """As written: bare (``den312d.map``) or with a folder (``maps/rooms/32room_000.map``)."""
    width: int
    height: int
    start: Pos
    goal: Pos
    optimal: float
    """The optimal length for 8 moves (straight 1, diagonal sqrt 2, no corner cutting)."""


class ScenFile(NamedTuple):
    """A ``.scen`` file read by `read_scen`; query ``i`` is on line ``i + 2`` (`line_of`)."""

    path: Path
    version: str
    """``"1"`` or ``"1.0"``, as the first line gives it."""
    queries: tuple[Query, ...]
    decimals: int
    """The most digits after the point among the optimal lengths: 8 in most files, 2 in the space-separated ones."""
    significant: int | None
    """Where the lengths are written to a number of significant digits rather than places (hog2's
    ``NAME.map.scen``: ``4.82843``, ``123.457``, ``942``), that number; None where every length has `decimals`
    places."""

    @property
    def tolerance(self) -> float:
        """How far a cost may lie from the file's optimal lengths and still count as optimal, for every query:
        1e-4 for 8-decimal files, 0.01 for 2-decimal ones (one unit in the last place, at least 1e-4); for a
        file of significant digits, the bound of its longest length."""
        if self.significant is None:
            return max(OPTIMAL_TOLERANCE, 10.0**-self.decimals)
        return self.tolerance_of(max((q.optimal for q in self.queries), default=0.0))

    def tolerance_of(self, optimal: float) -> float:
        """The tolerance for one query's length: `tolerance`, or for significant digits one unit in the last
        digit written (``123.457`` -> 1e-3, ``1234.57`` -> 0.01), at least 1e-4."""
        if self.significant is None:
            return self.tolerance
        digits_before_point = math.floor(math.log10(optimal)) + 1 if optimal >= 1 else 0
        return max(OPTIMAL_TOLERANCE, 10.0 ** (digits_before_point - self.significant))

    def line_of(self, index: int) -> int:
        """The file line (1-based) of query ``index``."""
        return index + 2


def read_scen(path: str | Path) -> ScenFile:
    """Read a ``.scen`` file: its version line, then one query a line, tabs or spaces between the fields.

    Blank lines may end the file, nowhere else. A map name may hold spaces where tabs separate the fields (and in
    the space-separated dialect too: the name is what lies between the bucket and the last seven numbers).
    """
    path = Path(path)
    lines = read_text_file(path, "scenario file").removeprefix("\ufeff").split("\n")
    lines = [line.removesuffix("\r") for line in lines]
    while len(lines) > 1 and not lines[-1].strip():
        lines.pop()
    words = lines[0].split()
    if len(words) != 2 or words[0] != "version" or words[1] not in SCEN_VERSIONS:
        raise InputError(f"{path}: line 1: expected 'version 1' or 'version 1.0', got {lines[0][:40]!r}")
    queries: list[Query] = []
    places: list[int] = []
    digits: list[int] = []
    for number, line in enumerate(lines[1:], start=2):
        query, length = _parse_query(line, f"{path}: line {number}")
        queries.append(query)
        whole, _, fraction = length.partition(".")
        places.append(len(fraction))
        digits.append(len((whole + fraction).lstrip("0")))
    if not queries:
        raise InputError(f"{path}: line 2: the file has no queries")
    fixed = len(set(places)) == 1
    return ScenFile(path, words[1], tuple(queries), max(places), None if fixed else max(digits))


def _parse_query(line: str, where: str) -> tuple[Query, str]:
    """One query line and its length as written; ``where`` (file and line) starts every error."""
    if not line.strip():
        raise InputError(f"{where}: a blank line among the queries")
    if "\t" in line:
        fields = [field.strip() for field in line.split("\t")]
        if len(fields) != 9:
            raise InputError(f"{where}: a query has 9 tab-separated fields, this line has {len(fields)}")
        bucket, map_name, *numbers = fields
    else:
        tokens = line.split()
        if len(tokens) < 9:
            raise InputError(f"{where}: a query has 9 fields, this line has {len(tokens)}")
        bucket, map_name, numbers = tokens[0], " ".join(tokens[1:-7]), tokens[-7:]
    names = ("bucket", "map width", "map height", "start x", "start y", "goal x", "goal y")
    ints = []
    for name, value in zip(names, (bucket, *numbers[:6]), strict=True):
        if not _is_count(value):
            raise InputError(f"{where}: the {name} is a whole number >= 0, got {value[:20]!r}")
        ints.append(int(value))
    length = numbers[6]
    if _LENGTH.fullmatch(length) is None:
        raise InputError(f"{where}: the optimal length is a decimal number >= 0, got {length[:20]!r}")
    if not map_name:
        raise InputError(f"{where}: the map name is empty")
    bucket_number, width, height, start_x, start_y, goal_x, goal_y = ints
    if width < 1 or height < 1:
        raise InputError(f"{where}: the map size {width} x {height} has no cells")
    query = Query(bucket_number, map_name, width, height, (start_x, start_y), (goal_x, goal_y), float(length))
    for label, (x, y) in (("start", query.start), ("goal", query.goal)):
        if x >= width or y >= height:
            raise InputError(f"{where}: the {label} [{x}, {y}] is off the query's {width} x {height} map")
    return query, length


def scen_map_path(scen: ScenFile) -> Path:
    """The map the scenario file names, beside it: the last part of the map name, in the file's folder."""
    names = dict.fromkeys(PurePosixPath(q.map_name.replace("\\", "/")).name for q in scen.queries)
    if len(names) != 1:
        listed = ", ".join(list(names)[:3])
        raise InputError(f"{scen.path}: the queries name {len(names)} maps ({listed}); give the map")
    path = scen.path.parent / next(iter(names))
    if not path.is_file():
        raise InputError(f"{scen.path}: line 2: the map {scen.queries[0].map_name} is not beside it ({path})")
    return path


def check_queries_fit(scen: ScenFile, grid_map: Layout) -> None:
    """Every query's map size is the map's, and its start and goal are passable cells of it; otherwise one
    `InputError` line naming the file and the query's line."""
    size = (grid_map.width, grid_map.height)
    for index, query in enumerate(scen.queries):
        where = f"{scen.path}: line {scen.line_of(index)}"
        if (query.width, query.height) != size:
            raise InputError(
                f"{where}: the query is for a {query.width} x {query.height} map, the map is {size[0]} x {size[1]}"
            )
        for label, pos in (("start", query.start), ("goal", query.goal)):
            if not grid_map.is_free(pos):
                raise InputError(f"{where}: the {label} {list(pos)} is on a blocked cell of the map")


MAPS_ENV = "STEERABLE_MAPS"
"""The environment variable that names the folder of the Moving AI benchmark's maps, where ``--maps`` is not
given."""


def benchmark_folder(given: str | Path | None, *, needs_scen: bool = False) -> Path:
    """The folder of the benchmark's maps: ``given`` (``--maps``), else the one `MAPS_ENV` names; checked. The
    benchmark's files are not part of this repository: nothing has a default folder for them."""
    named = given or os.environ.get(MAPS_ENV)
    if not named:
        raise InputError(f"give --maps DIR, the folder of Moving AI .map and .scen files (or set {MAPS_ENV})")
    folder = Path(named)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder of Moving AI maps (give --maps DIR or set {MAPS_ENV})")
    if needs_scen and not any(folder.glob("*.scen")):
        raise InputError(f"{folder}: no .scen files (the Moving AI maps and their scenario files)")
    return folder
