"""The `fxc` command, and `python -m fxc`: glslang's warm-up started, then the CLI.

Why not `fxc.cli:run` directly: importing the command line and what it needs (the model,
lxml, then the generator and Jinja2) takes 0.1-0.3 s, and glslang's tables for the
targets take about 0.2 s more on the first compile. Started here from the raw arguments
(`fxc.glslang_warm.for_command`), before those imports, the tables are built on another
core while they run, which is most of a cold compile of a small document. Commands that
do not compile start nothing.
"""

from __future__ import annotations

import sys


def run() -> None:
    from .glslang_warm import for_command

    try:
        for_command(sys.argv[1:])
    except Exception:  # noqa: BLE001 - only a head start: the command itself reports problems
        pass
    from .cli import run as cli_run

    cli_run()


if __name__ == "__main__":
    run()
