"""kr16kin.files: what an input file may be, checked against the operating system's own file kinds."""

from __future__ import annotations

import os

import pytest

from kr16kin.errors import InputError
from kr16kin.files import check_input_file, read_input_bytes, read_input_text


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "in.dat"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="is a FIFO; expected a regular file"):
        read_input_text(fifo, what="KRL file")


@pytest.mark.parametrize("path, kind", [("/dev/zero", "a device"), ("/dev/null", "a device")])
def test_a_device_is_refused(path, kind):
    with pytest.raises(InputError, match=kind):
        read_input_bytes(path)


def test_a_folder_and_a_missing_file_are_named(tmp_path):
    with pytest.raises(InputError, match="is a folder"):
        check_input_file(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        check_input_file(tmp_path / "missing.csv", what="path file")


def test_size_limit_is_checked_before_reading(tmp_path):
    p = tmp_path / "big.csv"
    p.write_bytes(b"0" * 1001)
    with pytest.raises(InputError, match="1001 bytes; at most 1000"):
        read_input_bytes(p, max_bytes=1000)
    assert read_input_bytes(p, max_bytes=1001) == b"0" * 1001


def test_text_names_the_line_of_a_bad_byte_and_drops_a_bom(tmp_path):
    p = tmp_path / "a.txt"
    p.write_bytes(b"ok\nalso ok\nbad \xff here\n")
    with pytest.raises(InputError, match=r"a.txt:3: not utf-8 text \(byte 0xff\)"):
        read_input_text(p)
    p.write_bytes("\ufeffX;Y\n".encode("utf-8"))
    assert read_input_text(p) == "X;Y\n"
    p.write_bytes("Zähler".encode("cp1252"))
    assert read_input_text(p, encoding="cp1252") == "Zähler"
