"""fxc.toml_data: the TOML data files parsed once, then read back from beside the bytecode."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from fxc import pycache_files, toml_data
from fxc.resources import data_dir

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]


@pytest.fixture
def store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A store of this test's own, written (as bytecode is) although the tests run with -B."""
    where = tmp_path / "store.toml-data"
    monkeypatch.setattr(toml_data.pycache_files, "path_for", lambda _g, _s: str(where))
    monkeypatch.setattr(toml_data, "_store", [])
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    return where


def _fresh(monkeypatch: pytest.MonkeyPatch) -> None:
    """As a new process: the store read again from its file."""
    monkeypatch.setattr(toml_data, "_store", [])


def test_every_profile_reads_as_tomllib_parses_it(store: Path, monkeypatch) -> None:
    profiles = sorted(data_dir("profiles").glob("*.toml"))
    assert len(profiles) >= 6
    for path in profiles:
        with path.open("rb") as f:
            expected = tomllib.load(f)
        assert toml_data.load(path) == expected  # parsed, and stored
        _fresh(monkeypatch)
        assert toml_data.load(path) == expected  # from the store
    assert set(pycache_files.read(str(store))) == {str(p) for p in profiles}


def test_an_edited_file_is_parsed_again(tmp_path: Path, store: Path, monkeypatch) -> None:
    table = tmp_path / "t.toml"
    table.write_text('name = "one"\n')
    assert toml_data.load(table) == {"name": "one"}
    _fresh(monkeypatch)
    table.write_text('name = "three"\n')  # another size
    assert toml_data.load(table) == {"name": "three"}
    _fresh(monkeypatch)
    table.write_text('name = "four!"\n')  # the same size, another mtime
    os.utime(table, ns=(1, 1))
    assert toml_data.load(table) == {"name": "four!"}


def test_a_damaged_store_is_a_miss(tmp_path: Path, store: Path, monkeypatch) -> None:
    table = tmp_path / "t.toml"
    table.write_text("x = 1\n")
    toml_data.load(table)
    data = store.read_bytes()
    store.write_bytes(data[:-5])  # cut short
    _fresh(monkeypatch)
    assert toml_data.load(table) == {"x": 1}
    key = str(table)
    _fresh(monkeypatch)
    stamp = toml_data._stored()[key][0]
    toml_data._stored()[key] = (stamp, b"\x00not marshal")  # its entry damaged
    assert toml_data.load(table) == {"x": 1}


def test_each_call_gets_objects_of_its_own(tmp_path: Path, store: Path) -> None:
    table = tmp_path / "t.toml"
    table.write_text("[a]\nb = [1, 2]\n")
    first = toml_data.load(table)
    first["a"]["b"].append(3)
    assert toml_data.load(table) == {"a": {"b": [1, 2]}}


def test_a_second_process_does_not_parse_the_targets() -> None:
    """What it is for: with the store there, loading every target imports no TOML parser
    (one process fills the store, the next reads it)."""
    code = ("import sys; from fxc.targets import load_target; "
            "[load_target(n) for n in ('glsl', 'gles2', 'vulkan')]; "
            "print('tomllib' in sys.modules or 'tomli' in sys.modules)")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    runs = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, check=True).stdout.strip() for _ in range(2)]
    if not os.access(Path(toml_data.__file__).parent, os.W_OK):
        pytest.fail("fxc's package folder is read-only here: no store can be written")
    assert runs[1] == "False", runs
