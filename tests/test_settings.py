"""Settings: one pydantic-settings class, ``LAGRANGELAB_*`` variables, ranges, a ``.env`` file."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from annotated_types import Ge, Gt, Le, Lt
from pydantic import ValidationError

from lagrangelab.settings import RATES, Settings, SettingsError, _variable, settings_table

README = Path(__file__).resolve().parents[1] / "README.md"


def _bounded():
    """(field, variable, a value just outside a bound, the bound as printed)."""
    for name, info in Settings.model_fields.items():
        var = _variable(name, info)
        if var is None or name in {f for fs in RATES.values() for f in fs[:2]}:
            continue
        for m in info.metadata:
            if isinstance(m, Ge | Gt):
                low = m.ge if isinstance(m, Ge) else m.gt
                bad = low - 1 if info.annotation is int else (low if isinstance(m, Gt) else low / 2)
                yield name, var, bad
            if isinstance(m, Le | Lt):
                high = m.le if isinstance(m, Le) else m.lt
                yield name, var, high + 1 if info.annotation is int else high * 2


BOUNDED = list(_bounded())


def test_the_readme_lists_every_variable_as_the_class_writes_it():
    """The README's table is :func:`settings_table` itself: a new or changed field that is
    not pasted into the README fails here (run ``python -c 'from lagrangelab.settings
    import settings_table; print(settings_table())'``)."""
    text = README.read_text(encoding="utf-8")
    assert settings_table() in text
    rate_fields = {f for fs in RATES.values() for f in fs[:2]}
    for name, info in Settings.model_fields.items():
        var = _variable(name, info)
        if var is not None and name not in rate_fields:
            assert f"`{var}`" in text, name
    for var in RATES:
        assert f"`{var}`" in text


@pytest.mark.parametrize(("name", "var", "bad"), BOUNDED, ids=[b[1] for b in BOUNDED])
def test_a_value_out_of_range_names_its_variable_and_the_range(name, var, bad):
    assert len(BOUNDED) > 20  # every ranged setting is here, not a hand-picked few
    with pytest.raises(SettingsError) as err:
        Settings.from_env({var: str(bad)})
    message = str(err.value)
    assert message.startswith(f"{var}=") and "must be" in message
    info = Settings.model_fields[name]
    kinds = {Ge: "ge", Gt: "gt", Le: "le", Lt: "lt"}
    bounds = [getattr(m, kinds[type(m)]) for m in info.metadata if type(m) in kinds]
    assert all((f"{b:g}" if isinstance(b, float) else str(b)) in message for b in bounds), message


@pytest.mark.parametrize("var", list(RATES))
def test_a_rate_needs_a_count_and_seconds(var):
    with pytest.raises(SettingsError, match=var):
        Settings.from_env({var: "many/60"})
    with pytest.raises(SettingsError, match=f"{var}='3/0' \\(its seconds\\)"):
        Settings.from_env({var: "3/0"})
    count, seconds, _, _ = RATES[var]
    s = Settings.from_env({var: "7/45"})
    assert (getattr(s, count), getattr(s, seconds)) == (7, 45.0)


def test_not_a_number_and_not_a_boolean_name_their_variable():
    with pytest.raises(SettingsError, match="LAGRANGELAB_MAX_BODY='lots': must be in"):
        Settings.from_env({"LAGRANGELAB_MAX_BODY": "lots"})
    with pytest.raises(SettingsError, match="LAGRANGELAB_VIEWER='perhaps': must be one of"):
        Settings.from_env({"LAGRANGELAB_VIEWER": "perhaps"})


def test_a_dotenv_file_is_read_and_the_environment_wins(tmp_path, monkeypatch):
    (tmp_path / ".env").write_text(
        "LAGRANGELAB_PORT=9001\nLAGRANGELAB_MAX_WORK=5000\nLAGRANGELAB_HEAVY_RATE=3/30\n"
    )
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("LAGRANGELAB_MAX_WORK", "7000")
    s = Settings.from_env()
    assert (s.port, s.max_work, s.heavy_limit, s.heavy_window) == (9001, 7000, 3, 30.0)
    assert Settings.from_env({}).port == 8000  # a given mapping is all there is


def test_direct_construction_reads_no_variable(monkeypatch):
    """A test or a notebook gets the settings it names, whatever the shell exports;
    ``LAGRANGELAB_CACHE`` is the cache folder, never the ``cache`` switch."""
    monkeypatch.setenv("LAGRANGELAB_PORT", "1234")
    monkeypatch.setenv("LAGRANGELAB_CACHE", "/tmp/somewhere")
    monkeypatch.setenv("LAGRANGELAB_INSTRUCTOR_TOKEN", "from-the-shell")
    assert Settings().port == 8000 and Settings().instructor_token is None
    s = Settings.from_env()
    assert s.port == 1234 and s.cache is True and s.instructor_token == "from-the-shell"
    assert "from-the-shell" not in repr(s)


def test_settings_are_frozen_and_checked_when_built_directly():
    s = Settings(viewer=False)
    with pytest.raises(ValidationError):
        s.port = 1  # type: ignore[misc]
    with pytest.raises(ValidationError):
        Settings(port=70000)
    assert Settings(check_window=math.pi).check_window == math.pi
    assert Settings.from_env({}) == Settings()  # the same defaults either way
