"""A build stops taking documents once the file system refuses its writes as a whole: a
full disk, a quota, a mount gone read-only while it ran.

Why: every document after was compiled only for its tree, depfile and state to fail the
same way, three FXC117s each. The CTS corpus built into a full 3 MB tmpfs printed 1,444
of them (a 10,000-document tree, 30,000), with the one that says what happened at the
top. A bad document is its own problem and the rest of a batch is built; this is not a
document's problem. So the first document refused keeps its own diagnostics (what
failed, where), each one being built when it came is "not built", no further one is
started, and one error says how many and why. None of them has a new state, so the next
build takes each up; their old outputs stay as they were (every write is atomic). Ninja
and Bazel stop a build at its first failure unless told to keep going; fxc stops only
for this.
"""

from __future__ import annotations

from pathlib import Path

from ..diagnostics import file_system_refusal, make
from ..model import Diagnostic
from . import DocumentResult


def counted(res: DocumentResult) -> bool:
    """Whether `res` is one of the documents a `Refusal.note` counts (not built, and its
    one diagnostic the FXC117 `not_built` gives), whose own line a report leaves out."""
    return not res.built and [d.code for d in res.diagnostics] == ["FXC117"]


class Refusal:
    """One build's: the first refusal seen (`seen`), then what it cost (`note`)."""

    def __init__(self, outdir: Path) -> None:
        self.outdir = outdir
        self.reason: str | None = None  # os.strerror's text: "No space left on device"
        self.first: str | None = None  # the document it was met in
        self.not_built_count = 0

    def stopped(self) -> bool:
        return self.reason is not None

    def seen(self, res: DocumentResult) -> DocumentResult:
        """`res`, a document just built; "not built" instead where its writes were refused
        and an earlier document's already were (the first one's diagnostics say it). One
        up to date (its diagnostics an earlier build's, replayed) is not this build's."""
        if not res.rebuilt:
            return res
        why = next((w for d in res.diagnostics if (w := file_system_refusal(d))), None)
        if why is None:
            return res
        if self.reason is None:
            self.reason, self.first = why, res.source
            return res
        return self.not_built(res.source, res.manifest)

    def not_built(self, source: str, manifest: str) -> DocumentResult:
        """A document this build did not build (or whose writes were refused after the
        first): an error of its own, for the index and the API; `note` prints them all
        as one."""
        self.not_built_count += 1
        d = make("error", "FXC117", f"not built: the file system refused this build's writes "
                 f"({self.reason}); the next build takes it up",
                 file=f"{self.outdir}/{manifest}")
        return DocumentResult(source, manifest, False, 0, (), (d,), built=False)

    def note(self) -> Diagnostic | None:
        """The one error that says what the documents not built cost, or None."""
        if not self.not_built_count:
            return None
        return make("error", "FXC117", f"{self.not_built_count} more document(s) not built: "
                    f"the file system refused this build's writes ({self.reason}), first "
                    f"{self.first}'s, and the build stopped there; make room and build "
                    "again: the next build takes them up", file=str(self.outdir))
