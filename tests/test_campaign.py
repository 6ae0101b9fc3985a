"""Campaign CSV files as people write them: Excel's "CSV UTF-8" (BOM, CRLF), semicolons, other
column orders, other encodings, bad rows; oracle: the arrays written by ``write_campaign``."""

from __future__ import annotations

import io

import numpy as np
import pytest

from kr16kin.accuracy.campaign import read_campaign, write_campaign
from kr16kin.errors import InputError


@pytest.fixture()
def written(tmp_path):
    rng = np.random.default_rng(7)
    q, p = rng.uniform(-3, 3, (40, 6)), rng.uniform(-1.5, 1.5, (40, 3))
    f = write_campaign(tmp_path / "c.csv", q, p, comments=["tracker session 1"])
    return f, q, p


def _same(c, q, p):
    assert np.abs(c.q - q).max() < 1e-14 and np.abs(c.positions - p).max() < 1e-15


def test_round_trip(written):
    f, q, p = written
    c = read_campaign(f)
    _same(c, q, p)
    assert c.comments == ("tracker session 1",)


def test_excel_csv_utf8_with_bom_and_crlf(written, tmp_path):
    f, q, p = written
    excel = tmp_path / "excel.csv"
    excel.write_bytes(b"\xef\xbb\xbf" + f.read_text().replace("\n", "\r\n").encode())
    _same(read_campaign(excel), q, p)
    _same(read_campaign(io.StringIO("\ufeff" + f.read_text())), q, p)  # an open stream too


def test_semicolons_quotes_other_order_and_extra_columns(written, tmp_path):
    f, q, p = written
    lines = f.read_text().splitlines()
    header, rows = lines[1].split(","), [r.split(",") for r in lines[2:]]
    order = [8, 0, 7, 1, 6, 2, 5, 3, 4]
    text = ";".join(f'"{header[k]}"' for k in order) + ";operator\n"
    text += "".join(";".join(f'"{r[k]}"' for k in order) + ";anna\n" for r in rows)
    g = tmp_path / "semi.csv"
    g.write_text(text)
    _same(read_campaign(g), q, p)


def test_not_utf8_names_the_byte_and_the_line(written, tmp_path):
    f, _, _ = written
    lines = f.read_text().splitlines(keepends=True)
    lines.insert(30, "# gemessen von Jürgen\n")
    g = tmp_path / "latin.csv"
    g.write_bytes("".join(lines).encode("latin-1"))
    with pytest.raises(InputError, match=r"latin.csv: not UTF-8 text \(byte 0xfc at offset \d+, line 31\)"):
        read_campaign(g)


def test_every_bad_row_is_listed(written, tmp_path):
    f, _, _ = written
    lines = f.read_text().splitlines()
    lines[4] = lines[4].replace(lines[4].split(",")[2], "nan", 1)
    lines[6] = "1,2,3"
    lines[9] = "a,b,c,d,e,f,g,h,i"
    lines[11] = lines[11].replace(lines[11].split(",")[8], "inf")
    g = tmp_path / "bad.csv"
    g.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as e:
        read_campaign(g)
    assert str(e.value) == (f"{g}: rejected rows: line 5: NaN/inf in q3_deg; line 7: missing or non-numeric value; "
                            "line 10: missing or non-numeric value; line 12: NaN/inf in z_mm")


@pytest.mark.parametrize(("text", "message"), [
    ("", "no header row"), ("# only a comment\n", "no header row"),
    ("a,b,c\n1,2,3\n", "lacks the joint columns"),
    ("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n", "no data rows"),
])
def test_unusable_files(tmp_path, text, message):
    g = tmp_path / "x.csv"
    g.write_text(text)
    with pytest.raises(InputError, match=message):
        read_campaign(g)
    with pytest.raises(InputError, match="cannot read campaign"):
        read_campaign(tmp_path / "missing.csv")
