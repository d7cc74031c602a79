"""The Jinja2 environment of fxc's shader templates (`templates/*.j2`), and rendering.

Its own module, imported only by a process that renders a template: Jinja2 is the largest
import of a compile (20-30 ms), and a compile whose every program text the persistent
cache holds (`fxc.generate._text`) renders none, as an `fxc compile` under a build engine
or a small incremental `fxc build` mostly does.
"""

from __future__ import annotations

import os
import re
from functools import lru_cache
from pathlib import Path

import jinja2
import jinja2.bccache

from .cache import active as cache_folder
from .resources import data_dir


def render(name: str, **context) -> str:
    """Template `name` rendered with `context`, tidied."""
    text = _environment().get_template(name).render(**context)
    # One blank line at most, no trailing blanks: templates stay readable, output stays tidy.
    # (In C-speed string operations where they do: the two regular expressions this took
    # were a third of rendering a variant.)
    if " \n" in text or "\t\n" in text:
        text = re.sub(r"[ \t]+\n", "\n", text)
    while "\n\n\n" in text:  # each pass shortens every run of 3 or more newlines
        text = text.replace("\n\n\n", "\n\n")
    return text.strip("\n") + "\n"


class _CompiledTemplates(jinja2.FileSystemBytecodeCache):
    """The templates compiled to Python bytecode, as Python keeps a module's: in
    `templates/__pycache__/` where fxc may write there (a checkout, a user install), else
    in the persistent cache's folder (`DIR/jinja-v1/`), else nowhere.

    Why: compiling fxc's templates from their source is 60-70 ms in every process that
    generates a program, a third of what `fxc compile` of a small document costs when its
    programs are cached. Beside the templates, the compiled ones are part of fxc's code,
    as its modules' .pyc files are, and survive an emptied result cache. Jinja keys an
    entry on the template's name and file, checks its source's hash and the Python version
    on load, and writes through a temporary file and a rename, so concurrent runs and
    edited templates are safe. Any error reading or writing is a miss: the cache is an
    optimisation, never a cause of failure.
    """

    def load_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            super().load_bytecode(bucket)
        except (OSError, ValueError, EOFError, TypeError):
            bucket.reset()

    def dump_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            os.makedirs(self.directory, exist_ok=True)
            super().dump_bytecode(bucket)
        except OSError:
            pass


def _environment() -> jinja2.Environment:
    templates = data_dir("templates")
    if os.access(templates, os.W_OK):
        return _environment_for(templates / "__pycache__")
    folder = cache_folder()
    return _environment_for(None if folder is None else folder / "jinja-v1")


@lru_cache(maxsize=4)
def _environment_for(folder: Path | None) -> jinja2.Environment:
    """The templates' environment; with a `folder`, its compiled templates are kept there
    (`_CompiledTemplates`)."""
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(data_dir("templates"))),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        auto_reload=False,  # fxc's own files: they do not change during a run (2 stats a render)
        bytecode_cache=None if folder is None else _CompiledTemplates(str(folder)),
    )
