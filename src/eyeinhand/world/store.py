"""The map file: every plant's fruit hypotheses and stems in one SQLite database (standard library sqlite3).

Layout (schema version 1)::

    schema_version(version)                              one row
    plants(plant_id, saved_s)                            one row per stored plant, saved_s = wall time, s
    fruits(plant_id, fruit_id, x, y, z, covariance,      position m (base), covariance m^2 (JSON, 9 numbers,
           radius_m, ripeness, times_seen, status,       row-major), status one of model.STATUSES
           reason, last_update_s)
    fruit_views(plant_id, fruit_id, stamp_s, x, y, z)    camera positions (base, m) a fruit was seen from
    stems(plant_id, stem_id, x0, y0, z0, x1, y1, z1, radius_m)

Every write is one transaction (``with connection``: committed whole or rolled back), with
``synchronous=FULL``, so a crash or an exception mid-write leaves the previous state and a committed
status (a harvested fruit) survives the process. Opening migrates an older layout in one transaction
(v0: the first layout, a single ``fruit`` table without uncertainty, views or stems); a file of a
newer version, a corrupt file or a database that is not a map raises MapFileError and is left untouched.
"""
from __future__ import annotations

import json
import sqlite3
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from eyeinhand.errors import EyeInHandError
from eyeinhand.world.model import STATUSES, FruitHypothesis, SeenFrom, Stem

SCHEMA_VERSION = 1

_V1_TABLES = """
CREATE TABLE schema_version (version INTEGER NOT NULL);
CREATE TABLE plants (plant_id TEXT PRIMARY KEY, saved_s REAL NOT NULL);
CREATE TABLE fruits (
    plant_id TEXT NOT NULL REFERENCES plants(plant_id) ON DELETE CASCADE, fruit_id INTEGER NOT NULL,
    x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL, covariance TEXT NOT NULL, radius_m REAL NOT NULL,
    ripeness TEXT NOT NULL, times_seen INTEGER NOT NULL, status TEXT NOT NULL, reason TEXT NOT NULL,
    last_update_s REAL NOT NULL, PRIMARY KEY (plant_id, fruit_id));
CREATE TABLE fruit_views (
    plant_id TEXT NOT NULL, fruit_id INTEGER NOT NULL, stamp_s REAL NOT NULL,
    x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
    FOREIGN KEY (plant_id, fruit_id) REFERENCES fruits(plant_id, fruit_id) ON DELETE CASCADE);
CREATE TABLE stems (
    plant_id TEXT NOT NULL REFERENCES plants(plant_id) ON DELETE CASCADE, stem_id INTEGER NOT NULL,
    x0 REAL NOT NULL, y0 REAL NOT NULL, z0 REAL NOT NULL, x1 REAL NOT NULL, y1 REAL NOT NULL, z1 REAL NOT NULL,
    radius_m REAL NOT NULL, PRIMARY KEY (plant_id, stem_id));
"""
# one statement at a time: executescript would commit the open transaction first
_V1_STATEMENTS = [statement.strip() for statement in _V1_TABLES.split(";") if statement.strip()]


class MapFileError(EyeInHandError):
    """The map file cannot be used (corrupt, of a newer version, not a map); it was not changed."""


def _migrate_v0(connection: sqlite3.Connection) -> None:
    """v0 -> v1. v0 kept ``fruit(plant, id, x, y, z, radius, status)`` only: no uncertainty, views or stems;
    a fruit's radius becomes its position's standard deviation, statuses outside STATUSES become seen."""
    for statement in _V1_STATEMENTS[1:]:  # all but schema_version, which every migration ends with
        connection.execute(statement)
    rows = connection.execute("SELECT plant, id, x, y, z, radius, status FROM fruit").fetchall()
    for plant in sorted({r[0] for r in rows}):
        connection.execute("INSERT INTO plants VALUES (?, 0.0)", (plant,))
    for plant, fruit_id, x, y, z, radius, status in rows:
        covariance = json.dumps(list((radius**2 * np.eye(3)).ravel()))
        connection.execute("INSERT INTO fruits VALUES (?, ?, ?, ?, ?, ?, ?, 'unknown', 0, ?, '', 0.0)",
                           (plant, fruit_id, x, y, z, covariance, radius, status if status in STATUSES else "seen"))
    connection.execute("DROP TABLE fruit")


#: version -> the step that brings a database of that version to the next one
MIGRATIONS: dict[int, Callable[[sqlite3.Connection], None]] = {0: _migrate_v0}


class MapStore:
    """One map file. ``create``: make a new file when ``path`` does not exist (else MapFileError).

    One connection; calls from several threads must not overlap (the world_model node holds a lock).
    """

    def __init__(self, path: str | Path, create: bool = True):
        self.path = Path(path).expanduser()
        if not self.path.exists() and not create:
            raise MapFileError(f"no map file at {self.path}")
        if not self.path.exists():
            self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            # any thread may use the store (a node's timer and services) as long as the caller serialises them
            self._connection = sqlite3.connect(str(self.path), timeout=10.0, isolation_level=None,
                                               check_same_thread=False)
            self._connection.execute("PRAGMA synchronous = FULL")
            self._connection.execute("PRAGMA foreign_keys = ON")
            self._open()
        except sqlite3.DatabaseError as err:
            self.close()
            raise MapFileError(f"map file {self.path} is unreadable ({err}); it was left as it is") from None

    def close(self) -> None:
        connection = getattr(self, "_connection", None)
        if connection is not None:
            connection.close()
            self._connection = None

    def __enter__(self) -> MapStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- opening and migrating -------------------------------------------------------------------
    def _version(self) -> int | None:
        """The schema version; None for an empty database; MapFileError for one that is not a map."""
        if self._connection.execute("PRAGMA quick_check").fetchone()[0] != "ok":
            raise MapFileError(f"map file {self.path} is corrupt (sqlite quick_check failed); it was left as it is")
        tables = {r[0] for r in self._connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            return None
        if "schema_version" in tables:
            rows = self._connection.execute("SELECT version FROM schema_version").fetchall()
            if len(rows) != 1 or not isinstance(rows[0][0], int):
                raise MapFileError(f"map file {self.path} has a broken schema_version table; it was left as it is")
            return rows[0][0]
        if tables == {"fruit"}:
            return 0
        raise MapFileError(f"{self.path} is an SQLite database but not an eyeinhand map (tables: "
                           f"{', '.join(sorted(tables))}); it was left as it is")

    def _open(self) -> None:
        version = self._version()
        if version is not None and version > SCHEMA_VERSION:
            raise MapFileError(f"map file {self.path} has schema version {version}, newer than this eyeinhand's "
                               f"{SCHEMA_VERSION}; it was left as it is")
        if version == SCHEMA_VERSION:
            return
        with self._transaction():
            if version is None:
                for statement in _V1_STATEMENTS[1:]:
                    self._connection.execute(statement)
            else:
                for step in range(version, SCHEMA_VERSION):
                    MIGRATIONS[step](self._connection)
            self._connection.execute("DROP TABLE IF EXISTS schema_version")
            self._connection.execute(_V1_STATEMENTS[0])
            self._connection.execute("INSERT INTO schema_version VALUES (?)", (SCHEMA_VERSION,))

    @contextmanager
    def _transaction(self):
        """BEGIN IMMEDIATE ... COMMIT, or ROLLBACK on any exception (re-raised; sqlite's as MapFileError)."""
        try:
            self._connection.execute("BEGIN IMMEDIATE")
            try:
                yield
                self._connection.execute("COMMIT")
            except BaseException:
                if self._connection.in_transaction:
                    self._connection.execute("ROLLBACK")
                raise
        except sqlite3.Error as err:
            raise MapFileError(f"map file {self.path}: write failed, nothing changed ({err})") from None

    # --- reading ---------------------------------------------------------------------------------
    def plants(self) -> list[str]:
        return [r[0] for r in self._connection.execute("SELECT plant_id FROM plants ORDER BY plant_id")]

    def load(self, plant_id: str) -> tuple[list[FruitHypothesis], list[Stem]]:
        """A plant's fruits and stems (empty lists for a plant never saved)."""
        views: dict[int, list[SeenFrom]] = {}
        for fruit_id, stamp, x, y, z in self._connection.execute(
                "SELECT fruit_id, stamp_s, x, y, z FROM fruit_views WHERE plant_id = ? ORDER BY rowid", (plant_id,)):
            views.setdefault(fruit_id, []).append(SeenFrom(stamp, (x, y, z)))
        fruits = []
        for row in self._connection.execute(
                "SELECT fruit_id, x, y, z, covariance, radius_m, ripeness, times_seen, status, reason, last_update_s "
                "FROM fruits WHERE plant_id = ? ORDER BY fruit_id", (plant_id,)):
            fruit_id, x, y, z, covariance, radius, ripeness, seen, status, reason, updated = row
            try:
                matrix = np.array(json.loads(covariance), float).reshape(3, 3)
            except (ValueError, TypeError):
                raise MapFileError(f"map file {self.path}: fruit {fruit_id} of plant {plant_id!r} has a broken "
                                   "covariance") from None
            fruits.append(FruitHypothesis(fruit_id, np.array([x, y, z]), matrix, radius, ripeness, seen,
                                          tuple(views.get(fruit_id, ())), status, reason, updated))
        stems = [Stem(r[0], np.array(r[1:4]), np.array(r[4:7]), r[7]) for r in self._connection.execute(
            "SELECT stem_id, x0, y0, z0, x1, y1, z1, radius_m FROM stems WHERE plant_id = ? ORDER BY stem_id",
            (plant_id,))]
        return fruits, stems

    # --- writing ---------------------------------------------------------------------------------
    def save(self, plant_id: str, fruits, stems, saved_s: float) -> None:
        """Replace the plant's map with ``fruits`` and ``stems`` in one transaction."""
        with self._transaction():
            self._connection.execute("DELETE FROM plants WHERE plant_id = ?", (plant_id,))
            self._connection.execute("INSERT INTO plants VALUES (?, ?)", (plant_id, float(saved_s)))
            for fruit in fruits:
                self._connection.execute(
                    "INSERT INTO fruits VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (plant_id, fruit.id, *map(float, fruit.position), json.dumps([float(v) for v in
                                                                                  np.ravel(fruit.covariance)]),
                     float(fruit.radius_m), fruit.ripeness, fruit.times_seen, fruit.status, fruit.reason,
                     float(fruit.last_update_s)))
                self._connection.executemany(
                    "INSERT INTO fruit_views VALUES (?, ?, ?, ?, ?, ?)",
                    [(plant_id, fruit.id, v.stamp_s, *v.camera_position) for v in fruit.views])
            for stem in stems:
                self._connection.execute("INSERT INTO stems VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                         (plant_id, stem.id, *map(float, stem.start), *map(float, stem.end),
                                          float(stem.radius_m)))

    def clear(self, plant_id: str) -> int:
        """Delete a plant's map; returns how many fruits it had."""
        with self._transaction():
            count = self._connection.execute("SELECT COUNT(*) FROM fruits WHERE plant_id = ?",
                                             (plant_id,)).fetchone()[0]
            self._connection.execute("DELETE FROM plants WHERE plant_id = ?", (plant_id,))
        return int(count)
