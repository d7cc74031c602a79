"""`python -m fxc.render BACKEND`: one backend's worker process (see `worker`).

A module of its own, because `python -m fxc.render.worker` would run the worker module a
second time beside the copy the package already imported (runpy's RuntimeWarning, which
then stood in every crash report's stderr tail).
"""

import sys

from .worker import main

sys.exit(main())
