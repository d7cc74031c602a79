"""fxc.dataclass_code: the methods @dataclass writes for fxc's classes, compiled once.

Each test runs fresh interpreters with their bytecode (and so this cache) under a
PYTHONPYCACHEPREFIX of its own, so that what the checkout's __pycache__ holds, or whether
the environment writes bytecode, changes nothing here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# what the classes made do: the same in a run that compiled them and one that did not
_PROBE = r"""
import dataclasses, json, sys
from fxc import dataclass_code
from fxc.model import Diagnostic
from fxc.interface import Attribute

from otherlib import NotFxc  # another library's class: never the cache's

d = Diagnostic("warning", "FXC033", "an image is missing", file="a.dae", line=3)
e = dataclasses.replace(d, line=4)
try:
    d.line = 5
    frozen = False
except dataclasses.FrozenInstanceError:
    frozen = True
a = Attribute.__init__.__code__.co_varnames
print(json.dumps({"stats": dataclass_code.STATS, "repr": repr(d), "eq": [d == e, d == d],
                  "hash": hash(d) == hash(Diagnostic(**dataclasses.asdict(d))),
                  "frozen": frozen, "init": list(a), "other": repr(NotFxc()),
                  "files": sorted(t.rpartition("/")[2] for t in dataclass_code._tables)}))
"""


_OTHER = """import dataclasses

@dataclasses.dataclass(frozen=True)
class NotFxc:
    x: int = 1
"""


def _probe(prefix: Path, **env: str) -> dict:
    lib = prefix.parent / "lib"
    lib.mkdir(exist_ok=True)
    (lib / "otherlib.py").write_text(_OTHER)
    run_env = dict(os.environ, PYTHONPATH=f"{REPO}{os.pathsep}{lib}",
                   PYTHONPYCACHEPREFIX=str(prefix), **env)
    if "PYTHONDONTWRITEBYTECODE" not in env:
        run_env.pop("PYTHONDONTWRITEBYTECODE", None)
    proc = subprocess.run([sys.executable, "-c", _PROBE], env=run_env, capture_output=True,
                          text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def _files(prefix: Path) -> list[Path]:
    return sorted(prefix.rglob("*.dataclasses"))


def test_a_second_run_compiles_nothing_and_its_classes_behave_the_same(tmp_path: Path) -> None:
    tmp_path = tmp_path / "pycache"
    first = _probe(tmp_path)
    assert first["stats"]["compiled"] > 50 and first["stats"]["cached"] == 0
    assert "model.cpython" in " ".join(first["files"])
    assert _files(tmp_path), "atexit wrote no file"
    second = _probe(tmp_path)
    assert second["stats"] == {"compiled": 0, "cached": first["stats"]["compiled"]}
    assert {k: v for k, v in second.items() if k != "stats"} == \
        {k: v for k, v in first.items() if k != "stats"}
    assert first["frozen"] and first["eq"] == [False, True] and first["hash"]
    assert first["other"] == "NotFxc(x=1)"  # made, through the built-in exec
    assert list(tmp_path.rglob("otherlib.*.pyc"))  # bytecode, and no dataclass code
    assert not list(tmp_path.rglob("otherlib.*.dataclasses"))


def test_a_damaged_or_foreign_file_is_compiled_again_and_replaced(tmp_path: Path) -> None:
    tmp_path = tmp_path / "pycache"
    n = _probe(tmp_path)["stats"]["compiled"]
    for f in _files(tmp_path):
        f.write_bytes(b"\x00" * 4 + f.read_bytes()[4:])  # another Python's magic number
    assert _probe(tmp_path)["stats"] == {"compiled": n, "cached": 0}
    for f in _files(tmp_path):
        f.write_bytes(f.read_bytes()[:-40])  # cut short
    assert _probe(tmp_path)["stats"] == {"compiled": n, "cached": 0}
    assert _probe(tmp_path)["stats"] == {"compiled": 0, "cached": n}  # each rewritten


def test_nothing_is_written_where_bytecode_is_not(tmp_path: Path) -> None:
    tmp_path = tmp_path / "pycache"
    _probe(tmp_path)  # the __pycache__ folders made, as a checkout has them
    for f in _files(tmp_path):
        f.unlink()
    assert _probe(tmp_path, PYTHONDONTWRITEBYTECODE="1")["stats"]["compiled"] > 0
    assert _files(tmp_path) == []


def test_the_fxc_command_writes_it_before_it_leaves(tmp_path: Path) -> None:
    """`fxc` leaves with os._exit, which skips atexit: it saves first."""
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONPYCACHEPREFIX=str(tmp_path))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    proc = subprocess.run([sys.executable, "-m", "fxc", "inspect",
                           str(REPO / "examples" / "spheres-1.4.1.dae")], env=env,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert any(p.name.startswith("model.") for p in _files(tmp_path))


_LATE = r"""
import json, sys
import fxc  # installs the cache without importing dataclasses (the warm-up's head start)
before = "dataclasses" in sys.modules
import fxc.model  # its first import: given the cache's exec then
from fxc import dataclass_code
print(json.dumps({"before": before, "stats": dataclass_code.STATS}))
"""


def test_the_dataclasses_module_imported_after_fxc_gets_it_too(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONPYCACHEPREFIX=str(tmp_path))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    runs = [json.loads(subprocess.run([sys.executable, "-c", _LATE], env=env, text=True,
                                      capture_output=True, check=True).stdout)
            for _ in range(2)]
    assert [r["before"] for r in runs] == [False, False]
    assert runs[0]["stats"]["compiled"] > 20 and runs[0]["stats"]["cached"] == 0
    assert runs[1]["stats"] == {"compiled": 0, "cached": runs[0]["stats"]["compiled"]}
