"""tsov.check: a spec's description, and its errors with file, line and column."""

import pytest

import tsov
from conftest import DEFAULT_SPEC, FIXTURES


def test_check_describes_a_spec():
    d = tsov.check(DEFAULT_SPEC)
    assert d["name"] == "robotic_fish_default"
    assert (d["nx"], d["nu"], d["n"], d["tc"]) == (6, 2, 20, 6)
    assert d["states"] == ["X", "Y", "psi", "u", "v", "omega"]
    assert d["target"] == ["X_T", "Y_T"]
    assert d["input_bounds"] == [(0.0, 0.5), (-0.2, 0.2)]
    assert "tsov" in d["controllers"]


def test_a_bad_spec_raises_spec_error_with_its_position(tmp_path):
    src = (FIXTURES / "unicycle.nmpc").read_text()
    bad = src.replace("der psi = w;", "der psi = omega;")
    line = bad[: bad.index("der psi")].count("\n") + 1
    path = tmp_path / "bad.nmpc"
    path.write_text(bad)
    with pytest.raises(tsov.SpecError) as info:
        tsov.check(path)
    e = info.value
    assert isinstance(e, ValueError)
    assert e.file == str(path)
    assert (e.line, e.column) == (line, 11)
    assert "omega" in e.message
    assert str(e).startswith(f"{path}:{line}:11: error: ")


def test_a_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        tsov.check(tmp_path / "nope.nmpc")
