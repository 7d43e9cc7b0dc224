"""Readers for TSPLIB (.tsp, .atsp) and GTSPLIB (.gtsp) files: the benchmark instances of the solver layer.

Distances follow TSPLIB's definitions (Reinelt 1991; "TSPLIB 95" documentation, Sec. 2), which are integers:
EUC_2D and EUC_3D round to the nearest integer, CEIL_2D rounds up, ATT is the pseudo-Euclidean distance of att48 /
att532, GEO the great-circle distance on the idealised sphere. EXPLICIT matrices are read in the formats the
TSPLIB files use. GTSPLIB adds `GTSP_SETS : m` and a `GTSP_SET_SECTION` of lines `<set> <node> ... -1`
(Fischetti, Salazar-Gonzalez, Toth 1997). Nodes are 1-based in the files and 0-based here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

COORDINATE_TYPES = ("EUC_2D", "EUC_3D", "CEIL_2D", "ATT", "GEO")
MATRIX_FORMATS = ("FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW", "LOWER_DIAG_ROW")
PROBLEM_TYPES = ("TSP", "ATSP", "GTSP", "AGTSP")
SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "GTSP_SET_SECTION", "DISPLAY_DATA_SECTION",
            "TOUR_SECTION", "FIXED_EDGES_SECTION")


class TsplibFormatError(ValueError):
    """A TSPLIB/GTSPLIB file that cannot be read; the message names the file and line."""


@dataclass(frozen=True)
class Instance:
    name: str
    problem_type: str                  # TSP, ATSP, GTSP or AGTSP
    costs: np.ndarray                  # (n, n) int64 distances as TSPLIB defines them
    clusters: tuple[np.ndarray, ...] | None   # GTSP sets of 0-based node indices; None for a TSP
    coordinates: np.ndarray | None     # (n, 2 or 3) as given, for plotting; None for explicit matrices
    edge_weight_type: str
    comment: str = ""

    @property
    def dimension(self) -> int:
        return len(self.costs)


def read_tsplib(path: str | Path) -> Instance:
    """Read a TSPLIB or GTSPLIB file into an Instance with its full integer distance matrix."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise TsplibFormatError(f"{path}: cannot read: {exc}") from exc
    return parse_tsplib(lines, str(path))


def parse_tsplib(lines: list[str], source: str = "<text>") -> Instance:
    header: dict[str, str] = {}
    sections: dict[str, list[tuple[int, list[str]]]] = {}
    current = None
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line == "EOF":
            break
        keyword = line.split(":", 1)[0].strip().upper() if ":" in line else line.split()[0].upper()
        if keyword in SECTIONS:
            current = keyword
            sections[current] = []
            continue
        if ":" in line and not _is_numeric(line.split(":", 1)[0]):
            key, value = (part.strip() for part in line.split(":", 1))
            header[key.upper()] = value
            current = None
            continue
        if current is None:
            raise TsplibFormatError(f"{source} line {number}: expected 'KEY : value' or a section name, got {raw!r}")
        sections[current].append((number, line.split()))

    def need(key: str) -> str:
        if key not in header:
            raise TsplibFormatError(f"{source}: header has no {key}")
        return header[key]

    problem_type = need("TYPE").upper()
    if problem_type not in PROBLEM_TYPES:
        raise TsplibFormatError(f"{source}: TYPE {problem_type} is not one of {', '.join(PROBLEM_TYPES)}")
    dimension = _int(need("DIMENSION"), source, "DIMENSION")
    if dimension < 1:
        raise TsplibFormatError(f"{source}: DIMENSION must be positive, got {dimension}")
    weight_type = need("EDGE_WEIGHT_TYPE").upper()
    coordinates = None
    if weight_type in COORDINATE_TYPES:
        coordinates = _read_coordinates(sections.get("NODE_COORD_SECTION"), dimension, weight_type, source)
        costs = coordinate_distances(coordinates, weight_type)
    elif weight_type == "EXPLICIT":
        weight_format = header.get("EDGE_WEIGHT_FORMAT", "").upper()
        costs = _read_matrix(sections.get("EDGE_WEIGHT_SECTION"), dimension, weight_format, source)
    else:
        raise TsplibFormatError(f"{source}: EDGE_WEIGHT_TYPE {weight_type} is not supported "
                                f"(supported: {', '.join(COORDINATE_TYPES)}, EXPLICIT)")
    clusters = None
    if problem_type in ("GTSP", "AGTSP"):
        clusters = _read_sets(sections.get("GTSP_SET_SECTION"), dimension,
                              _int(need("GTSP_SETS"), source, "GTSP_SETS"), source)
    return Instance(header.get("NAME", Path(source).stem), problem_type, costs, clusters, coordinates,
                    weight_type, header.get("COMMENT", ""))


def coordinate_distances(coordinates: np.ndarray, weight_type: str) -> np.ndarray:
    """The TSPLIB distance matrix of the given coordinates (TSPLIB 95, Sec. 2.1-2.6), as int64."""
    xyz = np.asarray(coordinates, dtype=float)
    if weight_type == "GEO":
        return _geo_distances(xyz)
    difference = xyz[:, None, :] - xyz[None, :, :]
    squared = (difference ** 2).sum(axis=2)
    if weight_type in ("EUC_2D", "EUC_3D"):
        distances = np.floor(np.sqrt(squared) + 0.5)          # nint
    elif weight_type == "CEIL_2D":
        distances = np.ceil(np.sqrt(squared))
    elif weight_type == "ATT":
        pseudo = np.sqrt(squared / 10.0)
        rounded = np.floor(pseudo + 0.5)
        distances = np.where(rounded < pseudo, rounded + 1.0, rounded)
    else:
        raise ValueError(f"no coordinate distance for EDGE_WEIGHT_TYPE {weight_type}")
    return distances.astype(np.int64)


def gtsplib_clusters(costs: np.ndarray) -> tuple[np.ndarray, ...]:
    """The GTSPLIB clustering of a TSP instance (Fischetti, Salazar-Gonzalez, Toth 1997; the rule of
    ../shared/data/gtsplib/README.md): m = (n + 4) div 5 centres, the first the node farthest from node 1, each next
    the one farthest from the centres chosen so far (ties to the lowest node); every node joins its nearest centre
    (ties to the earliest chosen). Set k holds the nodes of the k-th centre, 0-based."""
    costs = np.asarray(costs)
    n = len(costs)
    count = (n + 4) // 5
    centres = [int(np.argmax(costs[0]))]          # argmax takes the lowest index of a tie
    nearest = costs[centres[0]].astype(float).copy()
    for _ in range(count - 1):
        candidate = np.where(np.isin(np.arange(n), centres), -np.inf, nearest)
        centres.append(int(np.argmax(candidate)))
        nearest = np.minimum(nearest, costs[centres[-1]])
    owner = np.argmin(costs[centres], axis=0)     # rows in choice order: a tie goes to the earliest chosen
    owner[centres] = np.arange(count)
    return tuple(np.flatnonzero(owner == k) for k in range(count))


def random_euclidean_gtsp(n: int, rng: np.random.Generator, side: float = 10_000.0, name: str | None = None
                          ) -> Instance:
    """A GTSPLIB-style instance: n points uniform on a side x side square (EUC_2D distances), clustered by
    gtsplib_clusters; named like GTSPLIB's '<m>rand<n>' unless given a name."""
    coordinates = np.round(rng.uniform(0.0, side, (n, 2)), 1)
    costs = coordinate_distances(coordinates, "EUC_2D")
    clusters = gtsplib_clusters(costs)
    return Instance(name or f"{len(clusters)}rand{n}", "GTSP", costs, clusters, coordinates, "EUC_2D",
                    "random uniform points, GTSPLIB clustering rule")


def _geo_distances(xy: np.ndarray) -> np.ndarray:
    # Coordinates are DDD.MM (degrees, minutes); the integer part is taken by truncation as in the TSPLIB
    # reference code (and Concorde, LKH), with TSPLIB's PI and earth radius.
    pi, radius = 3.141592, 6378.388
    degrees = np.trunc(xy)
    radians = pi * (degrees + 5.0 * (xy - degrees) / 3.0) / 180.0
    latitude, longitude = radians[:, 0], radians[:, 1]
    q1 = np.cos(longitude[:, None] - longitude[None, :])
    q2 = np.cos(latitude[:, None] - latitude[None, :])
    q3 = np.cos(latitude[:, None] + latitude[None, :])
    argument = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
    distances = np.floor(radius * np.arccos(argument) + 1.0).astype(np.int64)
    np.fill_diagonal(distances, 0)   # TSPLIB never uses d(i, i); 0 keeps a tour's cost its own
    return distances


def _read_coordinates(rows, dimension: int, weight_type: str, source: str) -> np.ndarray:
    if not rows:
        raise TsplibFormatError(f"{source}: EDGE_WEIGHT_TYPE {weight_type} needs a NODE_COORD_SECTION")
    width = 3 if weight_type == "EUC_3D" else 2
    coordinates = np.full((dimension, width), np.nan)
    for number, fields in rows:
        if len(fields) != width + 1:
            raise TsplibFormatError(f"{source} line {number}: expected '<node> {' '.join('xyz'[:width])}', "
                                    f"got {' '.join(fields)!r}")
        node = _int(fields[0], source, "node id", number)
        if not 1 <= node <= dimension:
            raise TsplibFormatError(f"{source} line {number}: node {node} is outside 1..{dimension}")
        try:
            coordinates[node - 1] = [float(value) for value in fields[1:]]
        except ValueError as exc:
            raise TsplibFormatError(f"{source} line {number}: coordinates are not numbers: {fields[1:]}") from exc
    missing = np.flatnonzero(np.isnan(coordinates).any(axis=1))
    if len(missing):
        listed = ", ".join(str(i + 1) for i in missing[:10])
        raise TsplibFormatError(f"{source}: NODE_COORD_SECTION lacks nodes {listed}")
    return coordinates


def _read_matrix(rows, dimension: int, weight_format: str, source: str) -> np.ndarray:
    if weight_format not in MATRIX_FORMATS:
        raise TsplibFormatError(f"{source}: EDGE_WEIGHT_FORMAT {weight_format or '(none)'} is not one of "
                                f"{', '.join(MATRIX_FORMATS)}")
    if not rows:
        raise TsplibFormatError(f"{source}: EXPLICIT weights need an EDGE_WEIGHT_SECTION")
    values = []
    for number, fields in rows:
        for field in fields:
            values.append(_int(field, source, "edge weight", number))
    n = dimension
    if weight_format == "FULL_MATRIX":
        cells = [(i, j) for i in range(n) for j in range(n)]
    elif weight_format == "UPPER_ROW":
        cells = [(i, j) for i in range(n) for j in range(i + 1, n)]
    elif weight_format == "LOWER_ROW":
        cells = [(i, j) for i in range(n) for j in range(i)]
    elif weight_format == "UPPER_DIAG_ROW":
        cells = [(i, j) for i in range(n) for j in range(i, n)]
    else:
        cells = [(i, j) for i in range(n) for j in range(i + 1)]
    if len(values) != len(cells):
        raise TsplibFormatError(f"{source}: {weight_format} of dimension {n} needs {len(cells)} weights, "
                                f"EDGE_WEIGHT_SECTION has {len(values)}")
    costs = np.zeros((n, n), dtype=np.int64)
    rows_index, columns_index = np.array(cells, dtype=np.int64).reshape(-1, 2).T
    costs[rows_index, columns_index] = values
    if weight_format != "FULL_MATRIX":
        costs[columns_index, rows_index] = values
    return costs


def _read_sets(rows, dimension: int, set_count: int, source: str) -> tuple[np.ndarray, ...]:
    if not rows:
        raise TsplibFormatError(f"{source}: TYPE GTSP needs a GTSP_SET_SECTION")
    # A set may continue over several lines until its -1, so read the section as one token stream.
    tokens = [(number, field) for number, fields in rows for field in fields]
    sets: dict[int, list[int]] = {}
    owner = np.full(dimension, -1)
    position = 0
    while position < len(tokens):
        number, field = tokens[position]
        set_id = _int(field, source, "set id", number)
        if not 1 <= set_id <= set_count or set_id in sets:
            raise TsplibFormatError(f"{source} line {number}: set id {set_id} is outside 1..{set_count} or repeated")
        members = []
        position += 1
        while True:
            if position >= len(tokens):
                raise TsplibFormatError(f"{source} line {number}: set {set_id} does not end with -1")
            number, field = tokens[position]
            position += 1
            node = _int(field, source, "node id", number)
            if node == -1:
                break
            if not 1 <= node <= dimension:
                raise TsplibFormatError(f"{source} line {number}: node {node} of set {set_id} is outside "
                                        f"1..{dimension}")
            if owner[node - 1] >= 0:
                raise TsplibFormatError(f"{source} line {number}: node {node} is in set {owner[node - 1]} and "
                                        f"set {set_id}")
            owner[node - 1] = set_id
            members.append(node - 1)
        if not members:
            raise TsplibFormatError(f"{source} line {number}: set {set_id} is empty")
        sets[set_id] = members
    if len(sets) != set_count:
        raise TsplibFormatError(f"{source}: GTSP_SETS is {set_count}, GTSP_SET_SECTION has {len(sets)} sets")
    return tuple(np.array(sets[k], dtype=np.int64) for k in range(1, set_count + 1))


def _is_numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _int(text: str, source: str, what: str, line: int | None = None) -> int:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value != int(value):
        where = f"{source} line {line}" if line is not None else source
        raise TsplibFormatError(f"{where}: {what} must be an integer, got {text!r}")
    return int(value)
