"""Outputs of the command line: never over an input, checked before the work, atomic, overwrite policy.

Oracles: the bytes of the input files before and after (a refused output leaves them
identical), the folder's listing (no output and no temporary file left behind after a
failure), ``os.stat`` (the written file's mode follows the umask like any other file).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest

from kr16kin.cli import main
from kr16kin.cli.exits import Exit
from kr16kin.cli.outputs import OutputPlan
from kr16kin.errors import OutputError


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("campaign")
    assert main(["errormodel", "simulate", "-n", "60", "--seed", "3", "-o", str(d / "c.csv")]) == 0
    return d / "c.csv"


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# ---------------------------------------------------------------- the plan itself


def test_plan_refuses_inputs_by_resolved_path(tmp_path, monkeypatch):
    src = tmp_path / "in.csv"
    src.write_text("x")
    (tmp_path / "link.csv").symlink_to(src)
    monkeypatch.chdir(tmp_path)
    for name in ("in.csv", "./in.csv", str(src), "sub/../in.csv", "link.csv"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OutputError, match="is also an input"), OutputPlan(["in.csv"]) as plan:
            plan.file(name)
    assert src.read_text() == "x"


def test_plan_refuses_the_same_file_twice_and_folders(tmp_path):
    with OutputPlan() as plan:
        plan.file(tmp_path / "a.json", "-o")
        with pytest.raises(OutputError, match="two outputs"):
            plan.file(tmp_path / "a.json", "--urdf-out")
        with pytest.raises(OutputError, match="is a folder"):
            plan.file(tmp_path, "--png")
        with pytest.raises(OutputError, match="does not exist"):
            plan.file(tmp_path / "nowhere" / "x.json")
        with pytest.raises(OutputError, match="not a regular file"):
            plan.file("/dev/null")
        with pytest.raises(OutputError, match="cannot write in /proc"):
            plan.file("/proc/x.json")
    assert listing(tmp_path) == []  # aborted: the reserved temporary file is gone


def test_commit_renames_into_place_and_says_replaced(tmp_path):
    old = tmp_path / "a.txt"
    old.write_text("old")
    os.chmod(old, 0o640)
    with OutputPlan() as plan:
        a, b = plan.file(old), plan.file(tmp_path / "b.txt")
        assert a.tmp.parent == tmp_path and a.tmp.suffix == ".txt" and old.read_text() == "old"
        a.tmp.write_text("new")
        b.tmp.write_text("b")
        lines = plan.commit()
    assert lines == [f"replaced {old}", f"wrote {tmp_path / 'b.txt'}"]
    assert old.read_text() == "new" and listing(tmp_path) == ["a.txt", "b.txt"]
    assert stat.S_IMODE(old.stat().st_mode) == 0o640  # the replaced file keeps its mode
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o666 & ~mask  # not mkstemp's 0600


def test_a_failure_before_the_commit_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), OutputPlan() as plan:
        f = plan.file(tmp_path / "a.txt")
        f.tmp.write_text("half")
        raise RuntimeError("the computation failed")
    assert listing(tmp_path) == []


def test_no_clobber_refuses_before_the_work(tmp_path):
    (tmp_path / "a.txt").write_text("keep")
    with pytest.raises(OutputError, match="--no-clobber"), OutputPlan(no_clobber=True) as plan:
        plan.file(tmp_path / "a.txt")
    assert (tmp_path / "a.txt").read_text() == "keep" and listing(tmp_path) == ["a.txt"]


def test_folder_output_is_created_at_once_and_removed_on_failure(tmp_path):
    target = tmp_path / "new" / "deeper"
    with pytest.raises(RuntimeError), OutputPlan() as plan:
        fo = plan.folder(target)
        assert target.is_dir()  # checked (created) before the work
        fo.file("x.csv").write_text("1")
        raise RuntimeError
    assert listing(tmp_path) == []
    with OutputPlan() as plan:
        fo = plan.folder(target)
        fo.file("x.csv").write_text("1")
        assert listing(target) == [fo.staging.name]
        assert plan.commit() == [f"wrote 1 files in {target}"]
    assert listing(target) == ["x.csv"]
    with OutputPlan(no_clobber=True) as plan, pytest.raises(OutputError, match="not empty"):
        plan.folder(target)
    (tmp_path / "file").write_text("")
    with OutputPlan() as plan, pytest.raises(OutputError, match="not a folder"):
        plan.folder(tmp_path / "file")


# ---------------------------------------------------------------- the commands


def test_fit_refuses_to_overwrite_its_campaign(campaign, capsys):
    before = campaign.read_bytes()
    assert main(["errormodel", "fit", str(campaign), "-o", str(campaign)]) == Exit.OUTPUT
    assert "is also an input" in capsys.readouterr().err
    assert campaign.read_bytes() == before


def test_fit_refuses_to_overwrite_its_urdf(campaign, tmp_path, capsys, kr16):
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(kr16.urdf_text)
    before = urdf.read_bytes()
    code = main(["errormodel", "fit", str(campaign), "--calibrate", "--urdf", str(urdf), "--urdf-out", str(urdf),
                 "-o", str(tmp_path / "m.json")])
    assert code == Exit.OUTPUT and "--urdf-out" in capsys.readouterr().err
    assert urdf.read_bytes() == before and listing(tmp_path) == ["robot.urdf"]


def test_fit_with_an_unwritable_output_writes_nothing(campaign, tmp_path, capsys):
    code = main(["errormodel", "fit", str(campaign), "--calibrate", "--urdf-out", str(tmp_path / "p.urdf"),
                 "-o", "/proc/x.json"])
    err = capsys.readouterr().err
    assert code == Exit.OUTPUT and "/proc/x.json" in err and "Traceback" not in err
    assert listing(tmp_path) == []  # p.urdf was checked, not written


def test_fit_writes_both_files_and_replaces_with_a_message(campaign, tmp_path, capsys):
    args = ["errormodel", "fit", str(campaign), "--calibrate", "--model", "none", "--urdf-out",
            str(tmp_path / "p.urdf"), "-o", str(tmp_path / "m.json")]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"wrote {tmp_path / 'm.json'}" in out and f"wrote {tmp_path / 'p.urdf'}" in out
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"replaced {tmp_path / 'm.json'}" in out and f"replaced {tmp_path / 'p.urdf'}" in out
    stamp = (tmp_path / "m.json").stat().st_mtime_ns
    assert main([*args, "--no-clobber"]) == Exit.OUTPUT
    assert "--no-clobber" in capsys.readouterr().err and (tmp_path / "m.json").stat().st_mtime_ns == stamp
    assert listing(tmp_path) == ["m.json", "p.urdf"]


def test_output_that_is_a_folder(campaign, tmp_path, capsys):
    for argv in (["errormodel", "fit", str(campaign), "-o", str(tmp_path)],
                 ["errormodel", "simulate", "-n", "5", "-o", str(tmp_path)],
                 ["view", "ik", "1200", "0", "1400", "0", "90", "0", "--kuka", "-o", str(tmp_path)]):
        assert main(argv) == Exit.OUTPUT, argv
        assert "is a folder" in capsys.readouterr().err
    assert listing(tmp_path) == []


def test_view_png_failure_leaves_no_page(tmp_path, capsys, monkeypatch):
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("KR16KIN_CHROMIUM", str(fake))
    out = tmp_path / "out"
    out.mkdir()
    code = main(["view", "ik", "1200", "0", "1400", "0", "90", "0", "--kuka", "-o", str(out / "v.html"),
                 "--png", str(out / "v.png")])
    err = capsys.readouterr().err
    assert code == Exit.ENVIRONMENT and "chromium" in err
    assert listing(out) == []


def test_view_track_refuses_to_overwrite_its_path_file(tmp_path, capsys):
    p = tmp_path / "path.csv"
    p.write_text("450,50,950,0,-140,0\n750,-50,1100,0,-140,0\n")
    before = p.read_bytes()
    assert main(["view", "track", "--path", str(p), "-o", str(p)]) == Exit.OUTPUT
    assert p.read_bytes() == before


def test_eval_reads_an_excel_campaign(campaign, tmp_path, capsys):
    text = campaign.read_text()
    excel = tmp_path / "excel.csv"
    excel.write_bytes(("\ufeff" + text).replace("\n", "\r\n").encode("utf-8"))  # Excel's "CSV UTF-8"
    assert main(["errormodel", "fit", str(campaign), "--model", "fourier", "--harmonics", "1", "-o",
                 str(tmp_path / "m.json")]) == 0
    capsys.readouterr()
    assert main(["errormodel", "eval", str(tmp_path / "m.json"), str(campaign), "--json"]) == 0
    plain = capsys.readouterr().out
    assert main(["errormodel", "eval", str(tmp_path / "m.json"), str(excel), "--json"]) == 0
    assert capsys.readouterr().out == plain
    latin = tmp_path / "latin.csv"
    latin.write_bytes(("# Messung Müller\n" + text).encode("latin-1"))
    assert main(["errormodel", "eval", str(tmp_path / "m.json"), str(latin)]) == Exit.INPUT
    err = capsys.readouterr().err
    assert "latin.csv" in err and "not UTF-8" in err and "line 1" in err


def test_eval_of_a_model_file_that_is_not_one(campaign, tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text("{}")
    assert main(["errormodel", "eval", str(bad), str(campaign)]) == Exit.INPUT
    assert "not a kr16kin error model" in capsys.readouterr().err
    np.testing.assert_equal(listing(tmp_path), ["m.json"])


# ---------------------------------------------------------------- folders replaced whole


def test_swap_folder_exchanges_whole_folders(tmp_path):
    from kr16kin.cli.outputs import swap_folder

    new, target = tmp_path / ".new", tmp_path / "store"
    new.mkdir()
    (new / "a").write_text("new")
    swap_folder(new, target)  # no target yet: a rename
    assert (target / "a").read_text() == "new" and not new.exists()
    new.mkdir()
    (new / "a").write_text("newer")
    swap_folder(new, target)
    assert (target / "a").read_text() == "newer" and (new / "a").read_text() == "new"  # the old one, for deletion


def test_only_a_marked_zarr_store_counts_as_a_map(tmp_path):
    """A store written by zarr itself (no marker) is not ours; ours with a user file added is not either."""
    import zarr

    from kr16kin.reach.store import MARKER, is_map_store

    plain = tmp_path / "plain.zarr"
    g = zarr.open_group(plain, mode="w")
    g.create_array("index", shape=(2, 2), dtype="f4")
    assert not is_map_store(plain)
    marked = tmp_path / "marked.zarr"
    (tmp_path / "plain.zarr").rename(marked)
    from kr16kin.reach import store as store_module

    (marked / MARKER).write_text(store_module._MARKER_TEXT)
    assert is_map_store(marked)
    (marked / "thesis.tex").write_text("work")
    assert not is_map_store(marked)
    assert not is_map_store(tmp_path / "missing") and not is_map_store(tmp_path)
