"""The SQLite map file: round trip, transactions, durability, migration, refusal of newer or corrupt files, the CLI."""
from __future__ import annotations

import json
import multiprocessing
import os
import sqlite3

import numpy as np
import pytest
from test_world_model import PLANT, camera_pose, detect, fuse, view

from eyeinhand import cli
from eyeinhand.world import store as store_module
from eyeinhand.world.model import WorldModel
from eyeinhand.world.store import SCHEMA_VERSION, MapFileError, MapStore


def a_model() -> WorldModel:
    model = WorldModel()
    fuse(model, [PLANT, PLANT + [0, 0.1, 0.02]], [-20.0, 0.0, 20.0])
    model.add_stem(PLANT - [0.02, 0, 0.3], PLANT + [-0.02, 0, 0.3], 0.008)
    return model


def assert_same_fruits(loaded, expected):
    assert [f.id for f in loaded] == [f.id for f in expected]
    for a, b in zip(loaded, expected):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.covariance, b.covariance)
        assert (a.radius_m, a.ripeness, a.times_seen, a.views, a.status, a.reason, a.last_update_s) == (
            b.radius_m, b.ripeness, b.times_seen, b.views, b.status, b.reason, b.last_update_s)


def test_round_trip(tmp_path):
    model = a_model()
    model.set_status(2, "failed", "IK found no solution", 4.0)
    with MapStore(tmp_path / "maps" / "map.sqlite") as store:
        store.save("plant_a", model.fruits(), model.stems(), 1.0)
        store.save("plant_b", model.fruits()[:1], [], 2.0)
    with MapStore(tmp_path / "maps" / "map.sqlite", create=False) as store:
        assert store.plants() == ["plant_a", "plant_b"]
        fruits, stems = store.load("plant_a")
        assert len(store.load("plant_b")[0]) == 1 and store.load("nobody") == ([], [])
    assert_same_fruits(fruits, model.fruits())
    (stem,) = stems
    np.testing.assert_array_equal(stem.start, model.stems()[0].start)
    assert stem.radius_m == 0.008 and stem.id == model.stems()[0].id


def test_second_visit_skips_harvested_and_retries_failed(tmp_path):
    model = a_model()
    model.set_status(1, "harvested")
    model.set_status(2, "failed", "lost the fruit")
    with MapStore(tmp_path / "m.sqlite") as store:
        store.save("p", model.fruits(), model.stems(), 0.0)
        fruits, stems = store.load("p")
    revisit = WorldModel()
    revisit.restore(fruits, stems)
    assert [f.id for f in revisit.fruits(["seen", "failed"])] == [2]
    assert revisit.fruit(1).status == "harvested"
    pose = camera_pose(35.0)  # another view of the failed fruit
    assert revisit.update(view(pose, 50.0), [detect(pose, PLANT + [0, 0.1, 0.02])]).assigned == (2,)
    assert revisit.add_stem(PLANT, PLANT + [0, 0, 0.1], 0.01).id == 4  # ids stay unique across visits


def test_an_interrupted_write_leaves_the_previous_state(tmp_path, monkeypatch):
    path = tmp_path / "m.sqlite"
    model = a_model()
    with MapStore(path) as store:
        store.save("p", model.fruits(), model.stems(), 0.0)
        model.set_status(1, "harvested")

        def failing():  # the second fruit's row breaks the write half-way
            yield model.fruits()[0]
            raise RuntimeError("power cut")
        with pytest.raises(RuntimeError, match="power cut"):
            store.save("p", failing(), model.stems(), 1.0)
        fruits, stems = store.load("p")
    assert [f.status for f in fruits] == ["seen", "seen"] and len(stems) == 1


def _save_harvested_and_die(path: str) -> None:
    model = a_model()
    model.set_status(1, "harvested")
    store = MapStore(path)
    store.save("p", model.fruits(), model.stems(), 0.0)
    os._exit(3)  # a crash right after the commit: no close, no clean-up


def test_a_harvested_status_survives_a_crash_after_commit(tmp_path):
    path = str(tmp_path / "m.sqlite")
    process = multiprocessing.get_context("fork").Process(target=_save_harvested_and_die, args=(path,))
    process.start()
    process.join(60)
    assert process.exitcode == 3
    with MapStore(path, create=False) as store:
        fruits, _ = store.load("p")
    assert [f.status for f in fruits] == ["harvested", "seen"]


def make_v0(path):
    """The first layout, by hand: one table, no version, no uncertainty."""
    connection = sqlite3.connect(path)
    connection.execute("CREATE TABLE fruit (plant TEXT, id INTEGER, x REAL, y REAL, z REAL, radius REAL, status TEXT)")
    connection.executemany("INSERT INTO fruit VALUES (?, ?, ?, ?, ?, ?, ?)", [
        ("p", 1, 1.0, -0.5, 0.2, 0.04, "harvested"), ("p", 2, 1.0, -0.4, 0.2, 0.05, "picked?"),
        ("q", 1, 0.9, 0.0, 0.3, 0.03, "seen")])
    connection.commit()
    connection.close()


def test_migration_from_v0(tmp_path):
    path = tmp_path / "old.sqlite"
    make_v0(path)
    with MapStore(path, create=False) as store:
        assert store.plants() == ["p", "q"]
        fruits, stems = store.load("p")
    assert [(f.id, f.status) for f in fruits] == [(1, "harvested"), (2, "seen")] and stems == []
    np.testing.assert_allclose(fruits[1].covariance, 0.05**2 * np.eye(3))
    np.testing.assert_allclose(fruits[0].position, [1.0, -0.5, 0.2])
    connection = sqlite3.connect(path)
    tables = {r[0] for r in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert connection.execute("SELECT version FROM schema_version").fetchall() == [(SCHEMA_VERSION,)]
    connection.close()
    assert "fruit" not in tables


def test_a_failing_migration_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "old.sqlite"
    make_v0(path)

    def broken(connection):
        store_module._migrate_v0(connection)
        raise sqlite3.OperationalError("disk full")
    monkeypatch.setitem(store_module.MIGRATIONS, 0, broken)
    with pytest.raises(MapFileError, match="disk full"):
        MapStore(path, create=False)
    connection = sqlite3.connect(path)
    assert {r[0] for r in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")} == {"fruit"}
    assert connection.execute("SELECT COUNT(*) FROM fruit").fetchone() == (3,)
    connection.close()


def newer(path):
    with MapStore(path) as store:
        store.save("p", a_model().fruits(), [], 0.0)
    connection = sqlite3.connect(path)
    connection.execute("UPDATE schema_version SET version = ?", (SCHEMA_VERSION + 1,))
    connection.commit()
    connection.close()


def corrupt(path):
    with MapStore(path) as store:
        store.save("p", a_model().fruits(), [], 0.0)
    data = bytearray(path.read_bytes())
    data[len(data) // 2:] = b"\xa5" * (len(data) - len(data) // 2)  # overwrite the pages after the header
    path.write_bytes(bytes(data))


def garbage(path):
    path.write_bytes(b"this is a YAML file, not a map\n" * 20)


def foreign(path):
    connection = sqlite3.connect(path)
    connection.execute("CREATE TABLE photos (name TEXT)")
    connection.commit()
    connection.close()


@pytest.mark.parametrize("make, match", [(newer, "newer"), (corrupt, "corrupt|malformed|unreadable"),
                                         (garbage, "unreadable"), (foreign, "not an eyeinhand map")])
def test_newer_corrupt_or_foreign_files_are_refused_untouched(tmp_path, make, match):
    path = tmp_path / "m.sqlite"
    make(path)
    before = path.read_bytes()
    with pytest.raises(MapFileError, match=match):
        MapStore(path)
    assert path.read_bytes() == before


def test_cli_show_and_clear(tmp_path, capsys):
    path = tmp_path / "m.sqlite"
    model = a_model()
    model.set_status(1, "harvested")
    with MapStore(path) as store:
        store.save("p", model.fruits(), model.stems(), 0.0)
    assert cli.main(["map", "show", "p", "--db", str(path), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert [f["status"] for f in shown["fruits"]] == ["harvested", "seen"] and len(shown["stems"]) == 1
    np.testing.assert_allclose(shown["fruits"][0]["position_m"], model.fruit(1).position, atol=1e-6)
    assert [f["confirmed"] for f in shown["fruits"]] == [f.confirmed for f in model.fruits()]
    assert cli.main(["map", "show", "p", "--db", str(path)]) == 0
    table = capsys.readouterr().out
    assert "2 fruits, 1 stems" in table and "harvested" in table
    assert cli.main(["map", "clear", "p", "--db", str(path)]) == 0
    assert "2 fruits" in capsys.readouterr().out
    assert cli.main(["map", "show", "p", "--db", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fruits"] == []
    garbage(path)
    assert cli.main(["map", "show", "p", "--db", str(path)]) == 1
    assert "unreadable" in capsys.readouterr().err
    assert cli.main(["map", "show", "p", "--db", str(tmp_path / "none.sqlite")]) == 1
    assert "no map file" in capsys.readouterr().err
