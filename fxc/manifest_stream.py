"""Write `manifest.json` as the compile goes, a material at a time, never whole in memory.

A library's manifest is tens of megabytes; as one dict tree it cost several times that in
memory, then again as one string and one bytes object. Each material entry is encoded as
soon as it is made (and may then be dropped), each document when its last material is
done, and the programs at the end. The bytes are exactly `fxc.compile.manifest_bytes`'
(sorted keys, compact separators), which the tests check: the top-level keys after
`documents` (format, fxc, programs, targets, version) all sort after it, and in a
document `materials` comes after `diagnostics`, which are complete only once its
materials are, so a document's material texts wait in a spool until then.

The file is written to a temporary file in the output folder and moved over the old one
with `os.replace` when complete (an identical old file is left alone, its mtime too), so
a reader, or a run killed part-way, only ever sees a whole manifest.
"""

from __future__ import annotations

import filecmp
import os
import shutil
import tempfile
from pathlib import Path

from .atomic import check_replaceable, discard, temporary_for
from .manifest import TABLES
from .manifest import canonical_json as dumps  # one value as the manifest spells it

SPOOL_BYTES = 8 << 20


class EncodedTables:
    """Table entries (`fxc.manifest.TABLES`: programs, techniques...) encoded once per run.

    Why: `fxc build` writes each program into the manifest of every document that names
    it, and encoding it again each time was most of writing those manifests (the CTS
    corpus: 145 programs over 430 documents). An id is a hash of its entry's content, so
    the text of (table, id) never changes within a run. The bytes are `dumps`' own.
    """

    def __init__(self, texts: dict[tuple[str, str], str] | None = None) -> None:
        # (table, id) -> the entry's text; `texts`: those known already (the canonical
        # JSON `fxc.manifest.ProgramTable` hashed for each id is that text)
        self.texts = texts if texts is not None else {}
        self.members: dict[tuple[str, str], str] = {}  # '"<id>":<text>', as listed

    def table(self, name: str, entries: dict) -> str:
        parts = []
        for key in sorted(entries):
            member = self.members.get((name, key))
            if member is None:
                text = self.texts.get((name, key))
                if text is None:
                    text = self.texts[name, key] = dumps(entries[key])
                member = self.members[name, key] = dumps(key) + ":" + text
            parts.append(member)
        return "{" + ",".join(parts) + "}"

    def object(self, value: dict) -> str:
        """`dumps(value)` for a manifest's top level, its tables from the encoded texts."""
        return "{" + ",".join(
            dumps(k) + ":" + (self.table(k, v) if k in TABLES and isinstance(v, dict)
                              else dumps(v))
            for k, v in sorted(value.items())) + "}"


class ManifestStream:
    """Opened on the manifest's path; then per document `material(...)` for each of its
    entries and `end_document`; then `finish` (or `abort`). A failed write (a full disk)
    stops the writing, and `finish` raises it: the batch goes on, the old file stays."""

    def __init__(self, path: Path, fresh: bool = False) -> None:
        """`fresh`: `path`'s folder was just made by this process (no old manifest)."""
        self.path = path
        self.replaces = not fresh and check_replaceable(path) is not None  # an old one
        self.tmp, f = temporary_for(path)
        self.file = f
        self.count = 0
        self.materials: tempfile.SpooledTemporaryFile | None = None  # see _spool
        self.n_materials = 0
        self.error: OSError | None = None  # a failed write (a full disk): raised by finish
        self._write('{"documents":[')

    def _write(self, text: str) -> None:
        if self.error is not None:
            return
        try:
            self.file.write(text.encode("utf-8"))
        except OSError as exc:  # the batch goes on; finish() reports it, nothing moves
            self.error = exc

    def _spool(self) -> tempfile.SpooledTemporaryFile:
        # a document's materials, until its diagnostics are known: in memory up to
        # SPOOL_BYTES, then in a temporary file beside the manifest; made at its first
        # material (`fxc build` streams thousands of manifests of one document each)
        if self.materials is None:
            self.materials = tempfile.SpooledTemporaryFile(SPOOL_BYTES,
                                                           dir=self.path.parent)
        return self.materials

    def material(self, entry: dict) -> None:
        self._spool().write((("," if self.n_materials else "") + dumps(entry))
                            .encode("utf-8"))
        self.n_materials += 1

    def end_document(self, source: str, version: str, diagnostics: list[dict]) -> None:
        head = {"collada_version": version, "diagnostics": diagnostics}
        self._write(("," if self.count else "") + dumps(head)[:-1] + ',"materials":[')
        if self.materials is not None:
            self.materials.seek(0)
            if self.error is None:
                try:
                    shutil.copyfileobj(self.materials, self.file, 1 << 20)
                except OSError as exc:
                    self.error = exc
            self.materials.close()
            self.materials, self.n_materials = None, 0
        self._write('],"source":' + dumps(source) + "}")
        self.count += 1

    def finish(self, rest: dict, encoded: EncodedTables | None = None) -> None:
        """Write the other top-level keys (the tables' texts from `encoded`, when given)
        and move the file into place."""
        if any(k <= "documents" for k in rest):
            raise ValueError("manifest keys must sort after 'documents' to be streamed")
        tail = dumps(rest) if encoded is None else encoded.object(rest)
        self._write("]" + ("," + tail[1:] if len(tail) > 2 else "}") + "\n")
        if self.error is None:
            try:
                self.file.close()
            except OSError as exc:
                self.error = exc
        if self.error is not None:
            raise self.error
        try:
            if self.replaces and filecmp.cmp(self.tmp, self.path, shallow=False):
                discard(self.tmp)  # unchanged: keep the old file and its mtime
                return
        except OSError:
            pass
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        """Leave the old manifest as it was and remove the partial one."""
        try:
            self.file.close()
        except OSError:
            pass
        discard(self.tmp)
