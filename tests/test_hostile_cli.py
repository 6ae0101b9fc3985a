"""Hostile input through the command line: every refusal is one line with its exit code, nothing is lost.

Each command runs as its own process (:mod:`tests.cli_runs`: forked from one driver, under an
address-space cap of 4 GiB and an alarm) in a scratch folder holding the user's files
(a thesis in a folder, a campaign, a model, an older map, a FIFO, path files). Oracles: the
documented exit codes (docs/cli.md), stderr (one line, no traceback, no library source
path), and the SHA-256 of every file of the folder before and after (inputs and older
outputs unchanged, no temporary left behind). The older map and the campaign are written
by the command line itself first; its zarr store is checked against zarr (the map's
arrays read back) and its marker file.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cli_runs import checksums, run_many

#: Time cap of one command [s] (a refusal takes well under a second once the driver is up).
TIME_CAP = 60


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """A folder of user files: thesis, campaign, model, an older map, a FIFO, hostile path files."""
    d = tmp_path_factory.mktemp("user")
    (d / "keep").mkdir()
    (d / "keep" / "thesis.tex").write_text("work\n")
    os.mkfifo(d / "fifo")
    (d / "dense.csv").write_text("".join("450,50,950,0,-140,0\n" for _ in range(50)))
    (d / "huge.csv").write_text("450,50,950,0,-140,0\n1e308,50,950,0,-140,0\n")
    urdf = (Path(__file__).parents[1] / "urdf" / "kr16_2.urdf").read_text()
    (d / "notamesh.stl").write_text("this is not a mesh\n")
    (d / "badmesh.urdf").write_text(urdf.replace("<visual>", f'<visual><geometry><mesh filename="{d}/notamesh.stl"/>'
                                                             '</geometry></visual><visual>', 1))
    setup = run_many([["errormodel", "simulate", "-n", "40", "--seed", "2", "-o", "c.csv"],
                      ["reach", "--resolution", "0.5", "--orientations", "2", "-o", "old.zarr", "--no-progress"]],
                     d, timeout=TIME_CAP)
    assert [r.code for r in setup] == [0, 0], [r.stderr for r in setup]
    return d


def _store_ok(store: Path) -> None:
    import zarr

    assert (store / ".kr16kin-map").is_file()
    index = zarr.open_array(store, path="index", mode="r")[...]
    assert index.ndim == 3 and np.all((index >= 0) & (index <= 1))


#: (argv, exit code, a word of the message): every kind of hostile input, one process each.
CASES: list[tuple[list[str], int, str]] = [
    # outputs: never a user's folder, never an input, refused before any work
    (["reach", "--resolution", "0.4", "--orientations", "4", "-o", "keep"], 4, "not a map kr16kin wrote"),
    (["reach", "--resolution", "0.4", "--orientations", "4", "-o", "."], 4, "working folder"),
    (["reach", "--resolution", "0.5", "--orientations", "2", "-o", "old.zarr", "--no-clobber"], 4, "--no-clobber"),
    (["reach", "--resolution", "0.5", "--orientations", "2", "-o", "old.zarr", "--html", "keep"], 4, "is a folder"),
    (["reach", "--resolution", "0.5", "-o", "nosuch://x/m.zarr"], 4, "unknown store protocol"),
    (["errormodel", "fit", "c.csv", "-o", "c.csv"], 4, "is also an input"),
    (["errormodel", "simulate", "-n", "5", "-o", "keep"], 4, "is a folder"),
    (["errormodel", "simulate", "-n", "5", "-o", "nowhere/x.csv"], 4, "does not exist"),
    (["errormodel", "fit", "c.csv", "--calibrate", "-o", "new.json", "--urdf-out", "/proc/x.urdf"], 4, "/proc"),
    (["errormodel", "simulate", "-n", "5", "-o", "a.csv", "--truth-urdf", "a.csv"], 4, "two outputs"),
    # limits before work
    (["reach", "--resolution", "1e-300"], 2, "more than 2^31"),
    (["reach", "--resolution", "True"], 2, "--resolution"),
    (["reach", "--resolution", "nan"], 2, "--resolution"),
    (["reach", "--resolution", "0.004"], 2, "--max-memory"),
    (["reach", "--resolution", "0.01", "--max-memory", "1G", "-o", "fine.zarr"], 2, "--max-memory"),
    (["reach", "--resolution", "0.02", "--html", "fine.html", "--max-memory", "1G"], 2, "--max-memory"),
    (["reach", "--orientations", "100000000"], 2, "--orientations"),
    (["reach", "--chunk", "100000"], 2, "--chunk"),
    (["reach", "--workers", "0"], 2, "--workers"),
    (["reach", "--scheduler", "not an address", "-o", "s.zarr"], 2, "scheduler address"),
    (["demo", "--samples", "100000000", "-o", "d"], 2, "--samples"),
    (["demo", "--points", "10000000", "-o", "d"], 2, "--points"),
    (["demo", "--counts", "5,10000000", "-o", "d"], 2, "--counts"),
    (["view", "track", "--samples", "100000000"], 2, "--samples"),
    (["view", "track", "--points", "10000000"], 2, "--points"),
    (["errormodel", "simulate", "-n", "1000000000", "-o", "x.csv"], 2, "-n"),
    (["errormodel", "simulate", "--noise-um", "inf", "-o", "x.csv"], 2, "--noise-um"),
    # inputs: regular files only, read through kr16kin.files
    (["view", "track", "--path", "fifo"], 3, "FIFO"),
    (["view", "track", "--path", "/dev/zero"], 3, "device"),
    (["info", "--urdf", "fifo"], 3, "FIFO"),
    (["ik", "1.2", "0", "1.4", "0", "1.5", "0", "--scene", "fifo"], 3, "FIFO"),
    (["errormodel", "eval", "fifo", "c.csv"], 3, "FIFO"),
    (["errormodel", "fit", "fifo", "-o", "m2.json"], 3, "FIFO"),
    (["errormodel", "fit", "keep", "-o", "m2.json"], 3, "folder"),
    (["view", "track", "--path", "dense.csv"], 3, "same position"),
    (["view", "track", "--path", "huge.csv"], 3, "huge.csv"),
    # clear refusals: one line, no library build path
    (["ik", "1.2", "0", "1.4", "0", "1.5", "nan"], 2, "finite"),
    (["ik", "1e308", "0", "1.4", "0", "1.5", "0"], 2, "within 1 km"),
    (["ik", "1.2", "0", "1.4", "0", "1.5", "0", "--tool", "1e308", "0", "0", "0", "0", "0"], 2, "--tool"),
    (["fk", "0", "0", "0", "0", "0", "0", "--base-frame", "0", "0", "0", "nan", "0", "0"], 2, "--base-frame"),
    (["ik", "1.2", "0", "1.4", "0", "1.5", "0", "--tool", "0", "0", "nan", "0", "0", "0"], 2, "--tool"),
    (["view", "ik", "1.2", "0", "1.4", "0", "1.5", "0", "--urdf", "badmesh.urdf", "-o", "v.html"], 3, "badmesh.urdf"),
]


@pytest.fixture(scope="module")
def runs(scratch):
    before = checksums(scratch)
    result = run_many([argv for argv, _, _ in CASES], scratch, timeout=TIME_CAP)
    return before, result


@pytest.mark.parametrize("i", range(len(CASES)), ids=[" ".join(c[0])[:60] for c in CASES])
def test_refused_in_one_line_with_its_code(runs, i):
    _, result = runs
    argv, code, word = CASES[i]
    r = result[i]
    assert r.code == code, (r.code, r.stderr)
    assert len(r.lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert word in r.lines[0], r.lines[0]
    assert not any(s in r.stderr for s in (".cpp", ".hpp", "/src/")), r.stderr
    assert r.seconds < TIME_CAP


def test_nothing_lost_nothing_left(runs, scratch):
    before, _ = runs
    assert checksums(scratch) == before  # inputs, the thesis, the older map: byte for byte; no temporary
    _store_ok(scratch / "old.zarr")


@pytest.mark.slow
def test_a_long_path_file_gives_a_result_or_a_refusal(tmp_path):
    """10^6 rows (a line, then a wiggle): a page, or one line; within the caps either way (16 s of CPU,
    47 s on the busy 2-core machine)."""
    rng = np.random.default_rng(7)
    rows = [f"{x:.4f},{y:.4f},1000,0,-140,0" for x, y in zip(np.linspace(450, 750, 1000), rng.uniform(-1, 1, 1000))]
    rows += [f"{750 + i * 1e-3:.4f},0,1000,0,-140,0" for i in range(1, 10**6 - 999)]
    (tmp_path / "million.csv").write_text("\n".join(rows) + "\n")
    (r,) = run_many([["view", "track", "--path", "million.csv", "-o", "t.html"]], tmp_path, timeout=2 * TIME_CAP)
    assert r.code in (0, 1, 3), r.stderr
    assert "Traceback" not in r.stderr and (r.code == 0 or len(r.lines) == 1), r.stderr
    assert r.code != 0 or (tmp_path / "t.html").stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == (["million.csv", "t.html"] if r.code == 0 else ["million.csv"])


def test_reach_replaces_its_own_map_whole(scratch, tmp_path):
    """A marked map is replaced (the new one has the new shape); a copy of it with a user file added is not."""
    import shutil

    import zarr

    store = tmp_path / "m.zarr"
    shutil.copytree(scratch / "old.zarr", store)
    shutil.copytree(scratch / "old.zarr", tmp_path / "mixed.zarr")
    (tmp_path / "mixed.zarr" / "notes.txt").write_text("mine\n")
    old_shape = zarr.open_array(store, path="index", mode="r").shape
    mixed = checksums(tmp_path / "mixed.zarr")
    a, b = run_many([["reach", "--resolution", "0.4", "--orientations", "2", "-o", "m.zarr", "--no-progress"],
                     ["reach", "--resolution", "0.4", "--orientations", "2", "-o", "mixed.zarr", "--no-progress"]],
                    tmp_path, timeout=TIME_CAP)
    assert a.code == 0 and "replaced m.zarr" in a.stdout, a.stderr
    _store_ok(store)
    assert zarr.open_array(store, path="index", mode="r").shape != old_shape
    assert b.code == 4 and "not a map kr16kin wrote" in b.stderr
    assert checksums(tmp_path / "mixed.zarr") == mixed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.zarr", "mixed.zarr"]  # no staging folder left
