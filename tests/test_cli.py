"""The ``lagrangelab`` command line: derive in three formats, errors, the progress display."""

from __future__ import annotations

import io
import json
import time

import pytest

from lagrangelab.cli import Progress, main
from lagrangelab.systems import module_ids


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_derive_json_parses_and_follows_the_api(capsys):
    assert main(["derive", "cartpole", "--format", "json", "--no-cache"]) == 0
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert d["system"]["id"] == "cartpole"
    assert d["steps"][0]["id"] == "coordinates"
    assert d["results"]["mass_matrix"]["expr"][1][1] == "l**2*m"
    assert d["results"]["equations"]["rhs"] == ["f", "0"]
    assert err == ""  # fast: no progress display


def test_derive_text(capsys):
    assert main(["derive", "cartpole"]) == 0
    out = capsys.readouterr().out
    assert "Euler" in out
    assert "Cart-pole (cartpole)" in out
    assert "D(q) =" in out and "B(q) =" in out
    assert "[ok  ] D(q) positive definite" in out


def test_derive_latex(capsys):
    assert main(["derive", "planar_elbow", "--format", "latex"]) == 0
    out = capsys.readouterr().out
    assert out.count(r"\[") == 14
    assert r"\ell_{c2}" in out


def test_derive_uses_the_disk_cache(capsys, private_cache):
    assert main(["derive", "falling_mass"]) == 0
    assert list((private_cache / "derivations").glob("falling_mass-*.pickle"))
    assert main(["cache", "clear"]) == 0
    assert "removed 1 cached derivation " in capsys.readouterr().out
    assert not list((private_cache / "derivations").glob("*.pickle"))


def test_unknown_system_exits_2_listing_the_ids(capsys):
    assert main(["derive", "nope"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert "unknown system 'nope'" in err
    for system_id in module_ids():
        assert system_id in err


def test_bad_format_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["derive", "cartpole", "--format", "pdf"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_progress_is_silent_for_fast_work():
    stream = io.StringIO()
    with Progress("demo", stream, delay=0.5) as cb:
        cb("energies", 0.0)
        cb("done", 1.0)
    assert stream.getvalue() == ""


def test_progress_shows_stages_for_slow_work():
    stream = io.StringIO()  # not a TTY: one plain line per stage
    with Progress("demo", stream, delay=0.05) as cb:
        cb("energies", 0.0)
        time.sleep(0.3)
        cb("checks", 0.5)
        time.sleep(0.7)
    text = stream.getvalue()
    assert "demo: energies (0%" in text
    assert "demo: checks (50%" in text
    assert "demo: done in" in text
    assert "\r" not in text
