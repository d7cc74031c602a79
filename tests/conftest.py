"""Test setup: make `tests/factories.py` importable whatever pytest's import mode, and give
the session its own glslang cache.

`fxc compile`/`fxc build` run by the tests keep a persistent cache (fxc/cache.py); without
this it would be the user's `~/.cache/fxc`, so one run's results could hide a change from
the next and the tests would fill a folder outside the checkout. A test that wants its own
cache still sets FXC_CACHE_DIR itself.
"""

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

if "FXC_CACHE_DIR" not in os.environ:
    _CACHE = tempfile.mkdtemp(prefix="fxc-test-cache-")
    os.environ["FXC_CACHE_DIR"] = _CACHE
    atexit.register(shutil.rmtree, _CACHE, True)
