"""Moving AI maps and scenario files: every shared map and .scen reads and fits, CRLF, the three .scen dialects
written by hand, one real query checked field by field, tolerances, and one-line refusals naming file and line."""

import re
from functools import cache
from pathlib import Path

import pytest

from steerable.errors import InputError
from steerable.maps.grid_map import GridMap
from steerable.maps.movingai import (
    MapLayout,
    Query,
    check_queries_fit,
    is_movingai_map,
    parse_map,
    read_scen,
    scen_map_path,
)
from tests.helpers import MOVINGAI, NO_MOVINGAI, movingai, needs_movingai


def _shared(pattern: str) -> list:
    """The shared files matching ``pattern`` as test parameters, or one skipped parameter without the folder."""
    if MOVINGAI is None or not MOVINGAI.is_dir():
        return [pytest.param(None, marks=pytest.mark.skip(reason=NO_MOVINGAI))]
    return [pytest.param(path, id=path.name) for path in sorted(MOVINGAI.glob(pattern))]


@cache
def _shared_map(path: Path) -> GridMap:
    return GridMap.from_file(path)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


SMALL_ROWS = ["@@@@@", "@.G.@", "@S@T@", "@...@"]
"""5 x 4; passable: (1, 1) (2, 1) (3, 1) (1, 2) (1, 3) (2, 3) (3, 3)."""
SMALL_MAP = "type octile\nheight 4\nwidth 5\nmap\n" + "\n".join(SMALL_ROWS) + "\n"


# --- .map -------------------------------------------------------------------------------------------------------


@needs_movingai
def test_the_shared_folder_holds_33_maps_and_32_scenario_files():
    assert len(list(movingai(".").glob("*.map"))) == 33
    assert len(list(movingai(".").glob("*.scen"))) == 32


@pytest.mark.parametrize("path", _shared("*.map"))
def test_every_shared_map_reads_with_the_passable_cells_of_its_text(path):
    lines = path.read_text().splitlines()
    height, width = int(lines[1].split()[1]), int(lines[2].split()[1])
    rows = lines[4 : 4 + height]
    passable = sum(row.count(".") + row.count("G") + row.count("S") for row in rows)

    grid_map = _shared_map(path)

    assert (grid_map.width, grid_map.height) == (width, height)
    assert width * height - len(grid_map.walls) == passable
    assert grid_map.start is None and grid_map.target is None


@needs_movingai
def test_a_shared_map_reads_cell_for_cell():
    path = movingai("den312d.map")
    rows = path.read_text().splitlines()[4:]
    walls = {(x, y) for y, row in enumerate(rows) for x, char in enumerate(row) if char in "@OTW"}
    assert _shared_map(path).walls == walls
    assert ("T" in rows[0]) and (0, 0) in walls  # trees block


def test_a_small_map_reads_cell_for_cell_and_g_s_are_ground_and_swamp(tmp_path):
    grid_map = GridMap.from_file(_write(tmp_path, "small.map", SMALL_MAP))
    assert (grid_map.width, grid_map.height) == (5, 4)
    assert sorted(set(grid_map.free_cells)) == [(1, 1), (1, 2), (1, 3), (2, 1), (2, 3), (3, 1), (3, 3)]
    assert grid_map.start is None and grid_map.target is None  # G and S are terrain, not start and goal


@pytest.mark.parametrize(
    "text",
    [
        SMALL_MAP.replace("\n", "\r\n"),  # CRLF everywhere
        "\r\n".join(SMALL_MAP.split("\n")[:4]) + "\r\n" + "\n".join(SMALL_ROWS),  # CRLF header, LF rows, no last LF
        "\ufeff\n" + SMALL_MAP + "\n\n",  # a BOM, a blank line before, blank lines after
        SMALL_MAP.replace("height 4", "height  4 "),
    ],
    ids=["crlf", "crlf-header-lf-rows", "bom-and-blank-lines", "extra-spaces"],
)
def test_crlf_a_bom_and_blank_ends_are_accepted(tmp_path, text):
    expected = GridMap.from_file(_write(tmp_path, "lf.map", SMALL_MAP))
    assert GridMap.from_file(_write(tmp_path, "other.map", text)) == expected


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "line 1: the file ends before its header line 'type octile'"),
        (SMALL_MAP.replace("type octile", "type hex"), "line 1: expected 'type octile'"),
        (SMALL_MAP.replace("height 4", "height four"), "line 2: expected 'height H'"),
        (SMALL_MAP.replace("height 4", "height 0"), "line 2: expected 'height H'"),
        (SMALL_MAP.replace("height 4\nwidth 5", "width 5\nheight 4"), "line 2: expected 'height H'"),
        (SMALL_MAP.replace("map\n", ""), "line 4: expected 'map'"),
        (SMALL_MAP.replace("height 4", "height 5"), "line 9: the map ends after 4 rows, the header's height is 5"),
        (SMALL_MAP.replace("height 4", "height 3"), "line 8: row 3 is past the header's height 3"),
        (SMALL_MAP.replace("width 5", "width 6"), "line 5: row 0 has 5 cells, the header's width is 6"),
        (SMALL_MAP.replace("@S@T@", "@S@T"), "line 7: row 2 has 4 cells, the header's width is 5"),
        (SMALL_MAP.replace("@S@T@", "@S#T@"), "line 7: '#' at column 2 is not a map character"),
        (SMALL_MAP.replace("@...@", "@.é.@"), "line 8: 'é' at column 2 is not a map character"),
        (SMALL_MAP.replace("@.G.@", "@.G.@\n"), "line 7: row 2 has 0 cells"),
    ],
    ids=[
        "empty",
        "type",
        "height-not-a-number",
        "height-zero",
        "height-width-swapped",
        "no-map-line",
        "too-few-rows",
        "too-many-rows",
        "wrong-width",
        "ragged",
        "unknown-char",
        "non-ascii",
        "blank-row",
    ],
)
def test_a_bad_map_is_one_line_naming_file_and_line(tmp_path, text, fragment):
    path = _write(tmp_path, "bad.map", text if text else "")
    with pytest.raises(InputError) as err:
        parse_map(text, source=path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{path}: ") and fragment in message, message
    if text:  # the empty file is an ASCII map to from_file (and refused as one)
        with pytest.raises(InputError, match=re.escape(fragment)):
            GridMap.from_file(path)


def test_from_file_reads_both_formats_and_keeps_the_ascii_messages(tmp_path):
    ascii_map = GridMap.from_file(_write(tmp_path, "rows.txt", "S..\n.#.\n..G\n"))
    assert (ascii_map.start, ascii_map.target, ascii_map.walls) == ((0, 0), (2, 2), frozenset({(1, 1)}))
    moving_ai = GridMap.from_file(_write(tmp_path, "rows.map", "type octile\nheight 3\nwidth 3\nmap\n...\n.@.\n...\n"))
    assert moving_ai.same_layout(ascii_map) and moving_ai.start is None
    with pytest.raises(InputError, match=r"rows\.txt: map row 1 has 'x' at column 1; allowed: #\.GS$"):
        GridMap.from_file(_write(tmp_path, "rows.txt", "S..\n.x.\n..G\n"))


@pytest.mark.parametrize(
    ("text", "expected"),
    [("type octile\n", True), ("\ufeff  \r\ntype octile", True), ("type\toctile", True), ("S..\n", False)],
)
def test_a_moving_ai_map_is_told_by_its_first_word(text, expected):
    assert is_movingai_map(text) is expected


def test_the_layout_says_which_cells_are_free():
    layout = parse_map(SMALL_MAP, source="small.map")
    assert (layout.width, layout.height, len(layout.walls)) == (5, 4, 13) and isinstance(layout, MapLayout)
    assert (
        layout.walls.mask.shape == (4, 5)
        and {(int(x), int(y)) for y, x in zip(*layout.walls.mask.nonzero(), strict=True)} == layout.walls
    )
    assert layout.is_free((1, 2)) and not layout.is_free((2, 2)) and not layout.is_free((5, 0))


def test_commands_with_map_read_a_moving_ai_map(tmp_path, cli, cli_exit_2):
    open_map = _write(tmp_path, "open.map", "type octile\nheight 4\nwidth 6\nmap\n" + "......\n" * 4)
    code, out, _ = cli("scenarios", "random", "--map", open_map, "--count", "2", "--out", tmp_path / "s.json")
    assert code == 0 and "6x4 map with 0 walls" in out
    bad = _write(tmp_path, "bad.map", SMALL_MAP.replace("@S@T@", "@S?T@"))
    cli_exit_2(["scenarios", "random", "--map", bad, "--out", tmp_path / "t.json"], f"{bad}: line 7: '?' at column 2")


# --- .scen ------------------------------------------------------------------------------------------------------

TAB_8 = "version 1\n0\tsmall.map\t5\t4\t1\t1\t3\t3\t4.82842712\n1\tsmall.map\t5\t4\t1\t3\t3\t1\t4.82842712\n"
VERSION_1_0 = "version 1.0\r\n3\tmaps/x/small.map\t5\t4\t3\t1\t1\t3\t4.82842712\r\n"
SPACES_2 = "version 1\n0 small.map 5 4 1 1 3 1 2.00\n0 small.map 5 4 2 3 1 1 3.41\n"


@pytest.mark.parametrize(
    ("text", "version", "decimals", "tolerance"),
    [(TAB_8, "1", 8, 1e-4), (VERSION_1_0, "1.0", 8, 1e-4), (SPACES_2, "1", 2, 0.01)],
    ids=["tabs-8-decimals", "version-1.0-crlf", "spaces-2-decimals"],
)
def test_the_three_dialects_read(tmp_path, text, version, decimals, tolerance):
    _write(tmp_path, "small.map", SMALL_MAP)
    scen = read_scen(_write(tmp_path, "small.map.scen", text))
    assert (scen.version, scen.decimals, scen.significant) == (version, decimals, None)
    assert scen.tolerance == pytest.approx(tolerance)
    assert scen.path == tmp_path / "small.map.scen"
    assert scen_map_path(scen) == tmp_path / "small.map"
    check_queries_fit(scen, GridMap.from_file(scen_map_path(scen)))


def test_the_queries_read_field_by_field(tmp_path):
    tabs = read_scen(_write(tmp_path, "a.scen", TAB_8))
    assert tabs.queries == (
        Query(0, "small.map", 5, 4, (1, 1), (3, 3), 4.82842712),
        Query(1, "small.map", 5, 4, (1, 3), (3, 1), 4.82842712),
    )
    spaces = read_scen(_write(tmp_path, "b.scen", SPACES_2))
    assert spaces.queries[1] == Query(0, "small.map", 5, 4, (2, 3), (1, 1), 3.41)
    assert read_scen(_write(tmp_path, "c.scen", VERSION_1_0)).queries[0].map_name == "maps/x/small.map"
    assert tabs.line_of(1) == 3


def test_a_map_name_may_hold_spaces(tmp_path):
    _write(tmp_path, "my map.map", SMALL_MAP)
    for text in ("version 1\n0\tmy map.map\t5\t4\t1\t1\t3\t1\t2.0\n", "version 1\n0 my map.map 5 4 1 1 3 1 2.0\n"):
        scen = read_scen(_write(tmp_path, "spaced.scen", text))
        assert scen.queries[0].map_name == "my map.map"
        assert scen_map_path(scen) == tmp_path / "my map.map"


def test_lengths_to_significant_digits_get_a_tolerance_each(tmp_path):
    text = "version 1\n" + "".join(
        f"0\tm.map\t2000\t2000\t0\t0\t1\t1\t{length}\n" for length in ("4.82843", "123.457", "1234.57", "942")
    )
    scen = read_scen(_write(tmp_path, "sig.scen", text))
    assert (scen.decimals, scen.significant) == (5, 6)
    tolerances = [scen.tolerance_of(q.optimal) for q in scen.queries]
    assert tolerances == pytest.approx([1e-4, 1e-3, 1e-2, 1e-3])
    assert scen.tolerance == pytest.approx(1e-2)  # the bound of the longest
    assert scen.tolerance_of(0.0) == pytest.approx(1e-4)


SCEN_ERRORS = [
    ("", "line 1: expected 'version 1' or 'version 1.0'"),
    ("0\tsmall.map\t5\t4\t1\t1\t3\t3\t4.82842712\n", "line 1: expected 'version 1' or 'version 1.0'"),
    ("version 2\n", "line 1: expected 'version 1' or 'version 1.0', got 'version 2'"),
    ("version 1\n", "line 2: the file has no queries"),
    ("version 1\n0\tsmall.map\t5\t4\t1\t1\t3\t3\n", "line 2: a query has 9 tab-separated fields, this line has 8"),
    ("version 1\n0 small.map 5 4 1 1 3 3\n", "line 2: a query has 9 fields, this line has 8"),
    (TAB_8.replace("\t3\t3\t", "\t3\tthree\t"), "line 2: the goal y is a whole number >= 0, got 'three'"),
    (TAB_8.replace("\t1\t3\t3\t1\t", "\t-1\t3\t3\t1\t"), "line 3: the start x is a whole number >= 0, got '-1'"),
    (SPACES_2.replace("3.41", "3,41"), "line 3: the optimal length is a decimal number >= 0, got '3,41'"),
    (SPACES_2.replace("3.41", "nan"), "line 3: the optimal length is a decimal number >= 0, got 'nan'"),
    (SPACES_2.replace(" 2 3 1 1 ", " 2 4 1 1 "), "line 3: the start [2, 4] is off the query's 5 x 4 map"),
    (TAB_8.replace("\t5\t4\t1\t1\t3\t3\t", "\t5\t4\t1\t1\t5\t3\t"), "line 2: the goal [5, 3] is off the query's"),
    (TAB_8.replace("\t5\t4\t1\t1", "\t0\t4\t1\t1"), "line 2: the map size 0 x 4 has no cells"),
    (TAB_8.replace("\n1\t", "\n\n1\t"), "line 3: a blank line among the queries"),
]


@pytest.mark.parametrize(("text", "fragment"), SCEN_ERRORS)
def test_a_bad_scenario_file_is_one_line_naming_file_and_line(tmp_path, text, fragment):
    path = _write(tmp_path, "bad.scen", text)
    with pytest.raises(InputError) as err:
        read_scen(path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{path}: ") and fragment in message, message


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (TAB_8.replace("\t5\t4\t1\t3\t3\t1\t", "\t6\t4\t1\t3\t3\t1\t"), "line 3: the query is for a 6 x 4 map"),
        (TAB_8.replace("\t1\t3\t3\t1\t", "\t1\t3\t2\t2\t"), "line 3: the goal [2, 2] is on a blocked cell"),
        (TAB_8.replace("\t1\t1\t3\t3\t", "\t0\t0\t3\t3\t"), "line 2: the start [0, 0] is on a blocked cell"),
    ],
    ids=["size", "goal-on-a-wall", "start-on-a-wall"],
)
def test_queries_that_do_not_fit_the_map_are_refused(tmp_path, text, fragment):
    grid_map = GridMap.from_file(_write(tmp_path, "small.map", SMALL_MAP))
    scen = read_scen(_write(tmp_path, "small.map.scen", text))
    with pytest.raises(InputError) as err:
        check_queries_fit(scen, grid_map)
    message = str(err.value)
    assert "\n" not in message and message.startswith(f"{scen.path}: ") and fragment in message, message
    with pytest.raises(InputError, match=re.escape(fragment)):  # the bare layout fits the same way
        check_queries_fit(scen, parse_map(SMALL_MAP, source="small.map"))


def test_the_map_of_a_scenario_file_must_be_beside_it(tmp_path):
    scen = read_scen(_write(tmp_path, "a.scen", VERSION_1_0))
    with pytest.raises(InputError, match=r"a\.scen: line 2: the map maps/x/small\.map is not beside it"):
        scen_map_path(scen)
    two = read_scen(_write(tmp_path, "b.scen", TAB_8.replace("1\tsmall.map", "1\tother.map")))
    with pytest.raises(InputError, match=r"b\.scen: the queries name 2 maps \(small\.map, other\.map\)"):
        scen_map_path(two)


# --- the shared .scen files -------------------------------------------------------------------------------------

SIGNIFICANT_DIGIT_FILES = {"32room_000.map.scen", "maze512-32-0.map.scen", "random512-10-0.map.scen"}
"""hog2's own scenarios: map names with a folder, lengths to 6 significant digits. The other 29 (NAME-random-1)
are tab-separated with 8 decimals. All 32 say ``version 1``; none in shared is space-separated."""


@pytest.mark.parametrize("path", _shared("*.scen"))
def test_every_shared_scenario_file_reads_and_fits_its_map(path):
    scen = read_scen(path)
    lines = path.read_text().splitlines()
    assert scen.version == "1" and len(scen.queries) == len(lines) - 1
    if path.name in SIGNIFICANT_DIGIT_FILES:
        assert (scen.decimals, scen.significant) == (5, 6)
        assert "/" in scen.queries[0].map_name
    else:
        assert (scen.decimals, scen.significant, scen.tolerance) == (8, None, 1e-4)
        assert scen.queries[0].map_name == path.name.removesuffix("-random-1.scen") + ".map"
    check_queries_fit(scen, _shared_map(scen_map_path(scen)))


@needs_movingai
def test_one_real_query_read_by_hand():
    # den312d-random-1.scen line 2: "16 den312d.map 65 81 61 40 8 14 66.69848480" (tabs between).
    scen = read_scen(movingai("den312d-random-1.scen"))
    assert scen.queries[0] == Query(16, "den312d.map", 65, 81, (61, 40), (8, 14), 66.69848480)
    rows = (movingai("den312d.map")).read_text().splitlines()[4:]
    assert rows[40][61] == "." and rows[14][8] == "."
    # 32room_000.map.scen line 2: "1 maps/rooms/32room_000.map 512 512 479 146 477 142 4.82843".
    room = read_scen(movingai("32room_000.map.scen"))
    assert room.queries[0] == Query(1, "maps/rooms/32room_000.map", 512, 512, (479, 146), (477, 142), 4.82843)
    assert scen_map_path(room) == movingai("32room_000.map")
    assert room.tolerance_of(4.82843) == pytest.approx(1e-4)


def test_eight_moves_never_cut_a_corner():
    """A diagonal needs both cells beside it free, even where cutting the corner would be shorter."""
    grid_map = GridMap.from_rows(
        [
            "...",
            ".#.",
            "...",
        ]
    )
    down_right, up_left, down_left = 7, 4, 6  # MOVES_8's order: up, down, left, right, then the diagonals
    assert grid_map.step((0, 0), down_right) == ((0, 0), False)  # [1, 1] is the wall itself
    assert grid_map.step((1, 0), down_right) == ((1, 0), False)  # [1, 1] beside it: no cutting
    assert grid_map.step((2, 1), down_left) == ((2, 1), False)
    assert grid_map.step((2, 2), up_left) == ((2, 2), False)
    assert grid_map.step((0, 0), 5) == ((0, 0), True)  # up-right off the map: the run ends there
    open_map = GridMap.open(3, 3)
    assert open_map.step((1, 1), down_right) == ((2, 2), False)
    from steerable.planning.astar import astar_path

    # from the top middle to the bottom middle around the wall: cutting both corners would cost 2 sqrt 2 (2.83);
    # every diagonal here has the wall beside it, so the path is four straight moves round a side
    result = astar_path(~grid_map.wall_mask, (1, 0), (1, 2), moves=8)
    assert result.cost == 4.0 and len(result.path) == 5
    for (x, y), (nx, ny) in zip(result.path.tolist(), result.path.tolist()[1:], strict=False):
        action = [(0, -1), (0, 1), (-1, 0), (1, 0), (-1, -1), (1, -1), (-1, 1), (1, 1)].index((nx - x, ny - y))
        assert grid_map.step((x, y), action) == ((nx, ny), False)  # every move of the path is legal
