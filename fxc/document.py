"""Safe loading of COLLADA documents (.dae, .zae), URIs, ids and SID paths.

This is the only module that touches the file system for document data. Three rules make it
safe to run on files written by anyone:

- XML is parsed by a hardened lxml parser; a DOCTYPE that declares entities or names an
  external DTD is refused before parsing (FXC002), so no billion-laughs and no XXE.
- Every path (input, referenced document, image, archive member) is resolved, symlinks
  included, and must lie inside the asset root; anything else is refused (FXC007) without
  being opened.
- A .zae is read in memory, never extracted; unsafe members (absolute or escaping names,
  symlinks, oversized or absurdly compressed entries) refuse the whole archive (FXC006).

Inside the URI space an archive behaves like a folder: `models/a.zae/dir/doc.dae` names the
member `dir/doc.dae`, relative URIs of that document resolve next to it in the archive, and a
member that is itself a zip can be walked into (`a.zae/inner.zip/dir/doc.dae`). Every failure
is a Diagnostic appended to `Loader.diagnostics`; nothing here prints or raises to the caller.
"""

from __future__ import annotations

import io
import os
import posixpath
import re
import stat
import zipfile
import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from urllib.parse import quote, unquote, urljoin, urlsplit

from lxml import etree

from .diagnostics import make
from .inputs import is_utf8, printable_path, unlistable
from .limits import Limits, MiB
from .limits import current as current_limits
from .model import Diagnostic, Origin, Severity
from .real_paths import RealPaths

NAMESPACES = {
    "http://www.collada.org/2005/11/COLLADASchema": "1.4.1",
    "http://www.collada.org/2008/03/COLLADASchema": "1.5.0",
}
_VERSION_ATTRS = {"1.4.1": ("1.4.0", "1.4.1"), "1.5.0": ("1.5.0",)}
_XML_BASE = "{http://www.w3.org/XML/1998/namespace}base"

# The bounds themselves are fxc.limits.Limits (defaults there, `--limit` to change them).
RATIO_MIN_BYTES = 1024 * 1024  # the compression ratio is checked above this size

_ARCHIVE_SUFFIXES = (".zae", ".zip")
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_DRIVE = re.compile(r"^[A-Za-z]:(/|$)")  # C:/x (after backslashes became slashes)
_DRIVE_PATH = re.compile(r"^/[A-Za-z]:(/|$)")  # /C:/x, the path of file:///C:/x
_DRIVE_NETLOC = re.compile(r"^[A-Za-z]:$")  # file://C:/x puts the drive in the netloc
#: file://name.jpg, file://../textures/x.jpg: a relative path after "file://", which a URI
#: parser takes for a host name (group 1) and a path (group 2)
_FILE_RELATIVE = re.compile(r"^file://(\.\.?(?=$|/)|[^/?#]+(?=$|[?#]))(.*)$", re.IGNORECASE)
#: where a file written with another machine's absolute path is looked for, by its name
_BY_NAME_FOLDERS = ("", "textures", "images")
_ENCODING_ERRORS = {
    etree.ErrorTypes.ERR_INVALID_ENCODING,
    etree.ErrorTypes.ERR_UNSUPPORTED_ENCODING,
    etree.ErrorTypes.ERR_UNKNOWN_ENCODING,
    etree.ErrorTypes.ERR_ENCODING_NAME,
}
_UTF_NAMES = {"UTF-8", "UTF8", "UTF-16", "UTF-16LE", "UTF-16BE", "US-ASCII", "ASCII"}


class _Refuse(Exception):
    """An archive or member that must not be read; the message says why."""


@dataclass(frozen=True)
class _Loc:
    """Where bytes live: a resolved file inside the root, then member names of nested zips."""

    disk: Path
    members: tuple[str, ...] = ()


@dataclass
class _Archive:
    """A validated zip held in memory: normalized member name -> ZipInfo (files only).

    `inflated` counts the bytes actually decompressed from it so far: the headers bound
    each member, but a member read many times (an include used 2,000 times) is inflated
    each time, and that total is bounded too (Limits.archive_bytes).
    """

    zf: zipfile.ZipFile
    files: dict[str, zipfile.ZipInfo]
    inflated: int = 0


@dataclass(frozen=True)
class _Target:
    """A URI after joining and leniency: what it names, or why it names nothing."""

    kind: str  # ok | missing | refused | foreign | bad
    loc: _Loc | None = None
    display: str | None = None
    fragment: str = ""


@dataclass(frozen=True)
class Resource:
    """A file a document refers to (an image, an include), resolved but not read.

    `display` says where it was looked for, relative to the asset root, so output never holds
    absolute paths; for a Windows or network path it is that path, which cannot exist here.
    """

    uri: str
    display: str | None
    exists: bool
    refused: bool
    _loader: Loader | None = field(default=None, repr=False, compare=False)
    _loc: _Loc | None = field(default=None, repr=False, compare=False)

    def size(self) -> int:
        """The file's size in bytes, without reading it (a member's: its header's)."""
        if not self.exists or self._loader is None or self._loc is None:
            raise FileNotFoundError(f"{self.uri}: no such file")
        return self._loader.size_of(self._loc)

    def read_bytes(self) -> bytes:
        """The file's bytes; refused and missing resources raise as open() would."""
        if self.refused:
            raise PermissionError(f"{self.uri}: outside the asset root; refused")
        if not self.exists or self._loader is None or self._loc is None:
            raise FileNotFoundError(f"{self.uri}: no such file")
        try:
            return self._loader._read_loc(self._loc)
        except _Refuse as exc:
            raise PermissionError(f"{self.uri}: {exc}") from None


@dataclass(frozen=True)
class SidPath:
    """A parsed SID path: `start` is an id or "." (relative), then sids, then a selector."""

    start: str
    sids: tuple[str, ...]
    member: str | None = None
    indices: tuple[int, ...] = ()


class Document:
    """One parsed COLLADA document: its root element, version and id index."""

    def __init__(self, loader: Loader, display: str, root: etree._Element, loc: _Loc,
                 namespace: str, version: str,
                 lines: dict[etree._Element, int] | None = None) -> None:
        self.loader = loader
        self._lines = lines or {}  # elements past line 65,535 (libxml2 keeps 16 bits)
        self.display = display
        self.root = root
        self.namespace = namespace
        self.version = version
        self._loc = loc
        self._uri = loader._uri(loc)
        self._ids: dict[str, etree._Element] = {}
        again: dict[str, list[etree._Element]] = {}
        for el in self._with_ids():
            ident = el.get("id")
            if ident in self._ids:
                again.setdefault(ident, []).append(el)
            else:
                self._ids[ident] = el
        for ident, els in again.items():  # once per id: Illusoft writes an <image> per use
            lines = ", ".join(str(self.line(e)) for e in els[:5]) + (
                ", ..." if len(els) > 5 else "")
            times = "again at line" if len(els) == 1 else f"{len(els)} more times, lines"
            self.diag("warning", "FXC012", f"id {ident!r} is used {times} {lines} (first at "
                      f"line {self.line(self._ids[ident])}); the first one is used", els[0])

    def _with_ids(self) -> list[etree._Element]:
        """The document's elements that have an id, in document order, without the
        insides of `<extra>`.

        An `<extra>` holds an application's private data, at times a whole copy of the
        scene with the same ids: those are not ids of this document, so they may neither
        collide with its own (FXC012) nor be found by a URI, and nothing in them is read.
        One XPath, walked by libxml2: a walk of every element in Python was 0.1-0.2 ms a
        document, most of what indexing it cost (the CTS corpus: 160,000 elements).
        """
        ns = {"c": self.namespace} if self.namespace else None
        with_ids = self.root.xpath("//*[@id]")
        extra = "c:extra" if ns else "extra"
        # those in an <extra>, taken out by identity (lxml hands out one proxy per node
        # while one lives): not `[not(ancestor::c:extra)]`, which walks up from each, and
        # a document 250 levels deep with an id at each leaf took twice the Python walk
        hidden = self.root.xpath(f"//{extra}/descendant-or-self::*[@id]", namespaces=ns)
        if not hidden:
            return with_ids
        skip = set(hidden)
        return [el for el in with_ids if el not in skip]

    def __repr__(self) -> str:
        return f"<Document {self.display} COLLADA {self.version}>"

    def q(self, local: str) -> str:
        """The Clark name of a COLLADA element, for find/findall/iter."""
        return f"{{{self.namespace}}}{local}"

    def local(self, el: etree._Element) -> str:
        """The element's local name; '' for comments, PIs and entities."""
        tag = el.tag
        return tag.rpartition("}")[2] if isinstance(tag, str) else ""

    def by_id(self, id: str) -> etree._Element | None:
        return self._ids.get(id)

    def line(self, el: etree._Element | None) -> int | None:
        """The element's line; past 65,535 the one `_big_lines` counted."""
        if el is None:
            return None
        return self._lines.get(el, el.sourceline) if self._lines else el.sourceline

    def origin(self, el: etree._Element | None) -> Origin:
        return Origin(self.display, self.line(el))

    def diag(self, severity: Severity, code: str, message: str,
             el: etree._Element | None = None) -> Diagnostic:
        """Record a finding at `el`'s line of this document and return it."""
        d = make(severity, code, message, file=self.display, line=self.line(el))
        self.loader.diagnostics.append(d)
        return d

    def diag_at(self, severity: Severity, code: str, message: str, origin: Origin
                ) -> Diagnostic:
        """Record a finding at a place that is not an element of this document (a line of
        an included shader file, a line inside an element's text)."""
        d = make(severity, code, message, file=origin.file, line=origin.line)
        self.loader.diagnostics.append(d)
        return d

    def resolve_element(self, url: str, context: etree._Element | None = None,
                        ) -> tuple[Document, etree._Element] | None:
        """The element a URI names: `#id` here, `other.dae#id` in a document loaded once.

        A URI without a fragment names the other document's root. A bare `id` with no `#`
        that matches an id here is accepted with a warning (exporters write that).
        """
        text = url.strip()
        if not text:
            self.diag("error", "FXC009", "empty URI", context)
            return None
        if text.startswith("#"):
            return self._lookup(self, unquote(text[1:]), text, context)
        if "#" not in text and "/" not in text and text in self._ids:
            self.diag("warning", "FXC009", f"URI {text!r} lacks '#'; read as '#{text}'", context)
            return self, self._ids[text]
        target = self.loader._target(self, text, context)
        if target.kind != "ok" or target.loc is None:
            if target.kind != "refused":
                self.diag("error", "FXC010", f"{text!r}: document "
                          f"{target.display or text!r} not found", context)
            return None
        other = self if target.loc == self._loc else self.loader._load_loc(target.loc)
        if other is None:
            self.diag("error", "FXC010", f"{text!r}: document {target.display} could not "
                      "be loaded", context)
            return None
        if not target.fragment:
            return other, other.root
        return self._lookup(other, target.fragment, text, context)

    def _lookup(self, doc: Document, ident: str, url: str, context: etree._Element | None,
                ) -> tuple[Document, etree._Element] | None:
        el = doc.by_id(ident)
        if el is None:
            where = "" if doc is self else f" in {doc.display}"
            if any(e.get("id") == ident for e in doc.root.iter(etree.Element)):
                where += " (only inside an <extra>, whose ids are an application's own)"
            self.diag("error", "FXC008", f"{url!r}: no element with id {ident!r}{where}",
                      context)
            return None
        return doc, el

    def resolve_resource(self, uri: str, context: etree._Element | None = None) -> Resource:
        """Where a file URI (an image path) points, honouring xml:base; never raises."""
        t = self.loader._target(self, uri, context, by_name=True)
        if t.kind == "refused":
            return Resource(uri, None, exists=False, refused=True)
        exists = t.kind == "ok" and t.loc is not None
        return Resource(uri, t.display, exists, refused=False, _loader=self.loader,
                        _loc=t.loc if exists else None)

    def xml_bases(self, context: etree._Element | None) -> list[str]:
        """xml:base values on context and its ancestors, outermost first."""
        if context is None:
            return []
        out = [b for b in (context.get(_XML_BASE),) if b is not None]
        out += [a.get(_XML_BASE) for a in context.iterancestors() if a.get(_XML_BASE)]
        return out[::-1]


#: Loader codes about a file as a whole (refused DTDs and encodings, archives, sizes):
#: reported at line 1 where nothing narrower is known, so every diagnostic has a line.
_WHOLE_FILE = frozenset({"FXC002", "FXC006", "FXC011", "FXC015"})


#: Parsed documents a Loader keeps (the inputs and external documents used last).
KEEP_DOCUMENTS = 16


def _unquote_path(text: str) -> str:
    """A file URI's path as the file system names it: percent-escapes are bytes, and bytes
    that are not UTF-8 come back as the surrogates Python gives such a name (PEP 383),
    not as U+FFFD, which names no file (`Loader._uri` writes them)."""
    return unquote(text, errors="surrogateescape")


def _not_a_document(absolute: str) -> tuple[str, str]:
    """FXC003's severity and words for an input that is no file: nothing there, a link to
    nothing, a FIFO or a device (not opened: a FIFO would wait for a writer forever), a
    folder, or a folder a folder input's walk could not list (`fxc.inputs`), which stands
    for the documents it may hold: a warning, as it may hold none (a locked textures/)."""
    if not os.path.isdir(absolute):
        try:
            st = os.stat(absolute)
        except OSError:
            if os.path.islink(absolute):
                return "error", f"a link to {_link_target(absolute)}, which does not exist"
            return "error", "input file does not exist"
        return "error", f"is {_file_kind(st.st_mode)}, not a .dae or .zae file"
    why = unlistable(absolute)
    if why is not None:
        return "warning", (f"a folder that cannot be listed ({why}): the .dae and .zae "
                           "files in it, if any, were not read")
    return "error", "is a folder, not a .dae or .zae file"


def _link_target(link: str) -> str:
    try:
        return printable_path(os.readlink(link))
    except OSError:  # gone since
        return "a file"


def _file_kind(mode: int) -> str:
    """What stands where a document was named that is neither a file nor a folder."""
    for test, words in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                        (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device")):
        if test(mode):
            return words
    return "not a regular file"


class Loader:
    """Loads documents at most once each, refuses anything outside the asset root, and
    collects every diagnostic of loading and URI work in `diagnostics`, in order."""

    def __init__(self, root: Path | str, limits: Limits | None = None, *,
                 root_is_real: bool = False, digests: bool = False,
                 realpath: Callable[[str], str] | None = None) -> None:
        # root_is_real: the caller resolved it already (`fxc build`: one Loader per
        # document, the same root; resolving a path is a system call per component)
        self.root = Path(root) if root_is_real else Path(root).resolve()
        # realpath: what gives os.path.realpath's answers; by default each folder is
        # resolved once for all the documents and images this Loader looks up (a path's
        # realpath is an lstat per component: `fxc inspect` of the CTS corpus made 9,400
        # of them); `fxc build` gives the one its scan filled
        self._realpath = realpath or RealPaths().real
        # digests: the digest (`fxc.digest`, imported by a build only) of each file read
        # whole from disk, of the very bytes read (`fxc build` records them in a
        # document's state rather than reading it again)
        self.digests: dict[Path, str] | None = {} if digests else None
        if digests:
            from .digest import of_bytes
            self._digest = of_bytes
        # with digests, also each such file's (mtime_ns, size) as it was read: a build
        # tells by them a file changed while it was built (mtimes lag the clock by a tick)
        self.read_stats: dict[Path, tuple[int, int]] = {}
        self.limits = limits or current_limits()
        self.include_bytes: dict[_Loc, int] = {}  # per document: included bytes read so far
        self._big_lines: dict[etree._Element, int] = {}  # of the document parsed last
        self.diagnostics: list[Diagnostic] = []
        self._docs: dict[_Loc, Document | None] = {}
        self._parsed: dict[_Loc, None] = {}  # the parsed ones, least recently used first
        self._load_diags: dict[_Loc, tuple[Diagnostic, ...]] = {}  # replayed on a reload
        self._archives: dict[_Loc, _Archive | None] = {}
        # fxc build / --depfile (fxc/depfile.py): every file found inside the root (read or
        # just checked for, as images are) and every path looked for and not found
        self.found: dict[Path, None] = {}
        self.missing: dict[Path, None] = {}
        # a URI or xml:base with an absolute local path was followed: what the document
        # reads then depends on where the asset root is, not only on what lies below it
        # (`fxc build` takes a tree over to a moved root only without one,
        # fxc.build.relocation)
        self.absolute_paths = False

    # ------------------------------------------------------------------ public

    def load(self, path: str | Path) -> Document | None:
        """Load a .dae or .zae input (relative paths are taken from the cwd)."""
        given = printable_path(Path(path).as_posix())  # as diagnostics name it
        try:
            absolute = os.path.join(os.getcwd(), os.fspath(path))
        except (OSError, TypeError, ValueError):
            self._diag("error", "FXC003", "input path cannot be read", given)
            return None
        status, loc, display = self._locate(absolute)
        if status == "refused":
            self._diag("error", "FXC007", "input lies outside the asset root; refused "
                       "(name a wider --root to allow it)", given)
            return None
        if status == "unnamed":  # below the root (a folder above it may be named anyhow)
            self._diag("error", "FXC003", "its file name is not UTF-8 (the bytes shown as "
                       "\\xNN), which manifests and reports are written in; rename it "
                       "to read it", display)
            return None
        if status != "ok" or loc is None:
            severity, what = _not_a_document(absolute)
            # a link to nothing is named as given: `display` is where it points
            self._diag(severity, "FXC003", what,
                       given if os.path.islink(absolute) else display or given)
            return None
        return self._load_loc(loc)

    # ------------------------------------------------------------------ locations

    def _diag(self, severity: Severity, code: str, message: str, file: str | None = None,
              line: int | None = None) -> Diagnostic:
        if line is None and file is not None and code in _WHOLE_FILE:
            line = 1  # about the file as a whole: its first line, as linters report it
        d = make(severity, code, message, file=file, line=line)
        self.diagnostics.append(d)
        return d

    def _display(self, loc: _Loc) -> str:
        rel = loc.disk.relative_to(self.root).as_posix()
        return "/".join([rel, *loc.members])

    def _uri(self, loc: _Loc) -> str:
        path = "/".join([loc.disk.as_posix(), *loc.members])
        # the file system's bytes, percent-encoded: a folder whose name is not UTF-8 (the
        # project's, say) is a surrogate in Python, which quote() cannot encode as text
        return "file://" + quote(os.fsencode(path), safe="/")

    def _inside(self, p: Path) -> bool:
        return p == self.root or p.is_relative_to(self.root)

    def _locate(self, path: str) -> tuple[str, _Loc | None, str | None]:
        """Resolve an absolute path to a location: ("ok"|"missing"|"refused"|"bad"|"unnamed",
        loc, display); "unnamed": a name below the root that is not UTF-8 (display: `\\xNN`).

        Only paths already proven inside the root are stat'ed; archives on the way are
        walked into (an archive is a folder in URI space).
        """
        try:  # realpath, not Path.resolve(): 3.11's resolve() also stat()s the result
            resolved = Path(self._realpath(path))
        except (OSError, RuntimeError, ValueError):
            return "bad", None, None
        if not self._inside(resolved):
            return "refused", None, None
        display = resolved.relative_to(self.root).as_posix()
        if not is_utf8(display):  # below the root, a name no UTF-8 output can hold
            return "unnamed", None, printable_path(display)
        cur = resolved
        while True:
            try:
                if cur.is_file():
                    break
            except (OSError, ValueError):
                pass
            if cur == self.root:
                self.missing[resolved] = None
                return "missing", None, display
            cur = cur.parent
        self.found[cur] = None  # a file, or the archive holding the member
        if cur == resolved:
            return "ok", _Loc(cur), display
        if not cur.name.lower().endswith(_ARCHIVE_SUFFIXES):
            return "missing", None, display
        loc = _Loc(cur)
        members = self._find_member(loc, resolved.relative_to(cur).as_posix())
        if members is None:
            return "missing", None, display
        return "ok", _Loc(cur, members), display

    def _find_member(self, loc: _Loc, rest: str) -> tuple[str, ...] | None:
        """Member names leading to `rest` inside the archive at `loc` (nested zips walked)."""
        arch = self._archive(loc)
        if arch is None:
            return None
        if rest in arch.files:
            return (*loc.members, rest)
        parts = rest.split("/")
        for i in range(len(parts) - 1, 0, -1):
            prefix = "/".join(parts[:i])
            if prefix in arch.files and prefix.lower().endswith(_ARCHIVE_SUFFIXES):
                return self._find_member(_Loc(loc.disk, (*loc.members, prefix)),
                                         "/".join(parts[i:]))
        return None

    def read_display(self, display: str) -> bytes | None:
        """The bytes of a file or archive member named by its display path, under the same
        root, archive and size rules as every read; None when it is not there or refused."""
        status, loc, _ = self._locate(str(self.root / display))
        if status != "ok" or loc is None:
            return None
        try:
            return self._read_loc(loc)
        except (OSError, _Refuse):
            return None

    def _read_loc(self, loc: _Loc) -> bytes:
        """The bytes at a location; raises OSError or _Refuse (callers turn that into data)."""
        lim = self.limits
        if not loc.members:
            st = loc.disk.stat()
            if st.st_size > lim.file_bytes:
                raise _Refuse(over("file", st.st_size, "file_bytes", lim.file_bytes))
            data = loc.disk.read_bytes()
            if self.digests is not None:
                self.digests[loc.disk] = self._digest(data)
                self.read_stats[loc.disk] = (st.st_mtime_ns, st.st_size)
            return data
        parent = _Loc(loc.disk, loc.members[:-1])
        arch = self._archive(parent)
        name = loc.members[-1]
        if arch is None or name not in arch.files:
            raise FileNotFoundError(self._display(loc))
        info = arch.files[name]
        if arch.inflated + info.file_size > lim.archive_bytes:
            raise _Refuse(over("reading this member, the archive's inflated bytes",
                               arch.inflated + info.file_size, "archive_bytes",
                               lim.archive_bytes))
        try:
            with arch.zf.open(info) as f:
                data = f.read(lim.member_bytes + 1)
        except (zipfile.BadZipFile, RuntimeError, NotImplementedError, EOFError, ValueError,
                OSError, zlib.error) as exc:  # bad CRC, encrypted, unknown compression,
            # truncated, corrupt deflate data
            raise _Refuse(f"member cannot be read: {exc}") from None
        arch.inflated += len(data)
        if len(data) > lim.member_bytes or len(data) > info.file_size:
            raise _Refuse("member is larger than its header says")
        return data

    def size_of(self, loc: _Loc) -> int:
        """The size of the file or member at `loc` without reading it (its header's, for a
        member); raises OSError as stat does."""
        if not loc.members:
            return loc.disk.stat().st_size
        arch = self._archive(_Loc(loc.disk, loc.members[:-1]))
        if arch is None or loc.members[-1] not in arch.files:
            raise FileNotFoundError(self._display(loc))
        return arch.files[loc.members[-1]].file_size

    def _archive(self, loc: _Loc, data: bytes | None = None) -> _Archive | None:
        """The validated archive at `loc`, opened once; None (after FXC006) when unsafe."""
        if loc in self._archives:
            return self._archives[loc]
        display = self._display(loc)
        arch = None
        try:
            if len(loc.members) >= self.limits.archive_nesting:
                raise _Refuse(f"archives nested more than {self.limits.archive_nesting} deep "
                              "(limit archive_nesting)")
            if data is None:
                data = self._read_loc(loc)
            arch = open_zip(data, self.limits)
        except _Refuse as exc:
            self._diag("error", "FXC006", f"archive refused: {exc}", display)
        except OSError as exc:
            self._diag("error", "FXC003", f"cannot read archive: {exc.strerror or exc}",
                       display)
        self._archives[loc] = arch
        return arch

    def _target(self, doc: Document, uri: str, context: etree._Element | None,
                by_name: bool = False) -> _Target:
        """Join a URI with the document's URI and xml:base, leniently; emits FXC007/FXC009.

        With `by_name` (a file the document uses, not another document), an absolute path
        that names nothing here is looked for by its file name beside the document (FXC014).
        """
        line = doc.line(context)
        base = doc._uri
        bases = [self._lenient(doc, b, line) for b in doc.xml_bases(context)]
        for b in bases:
            base = urljoin(base, b)
        text = self._lenient(doc, uri.strip(), line)
        if not text:
            doc.diag("warning", "FXC009", "empty URI", context)
            return _Target("bad")
        absolute = any(t.startswith("/") or urlsplit(t).scheme for t in (*bases, text))
        parts = urlsplit(urljoin(base, text))
        fragment = unquote(parts.fragment)
        if parts.scheme.lower() != "file":
            doc.diag("error", "FXC007", f"{uri!r} is not a local file; fxc reads files under "
                     "the asset root only", context)
            return _Target("refused")
        netloc, path = parts.netloc, _unquote_path(parts.path)
        if _DRIVE_NETLOC.match(netloc):
            netloc, path = "", f"/{netloc}{path}"
        if netloc and netloc.lower() != "localhost":
            return self._foreign(doc, uri, f"//{netloc}{path}", f"names a file on host "
                                 f"{netloc!r}", fragment, context, by_name)
        if _DRIVE_PATH.match(path):
            return self._foreign(doc, uri, path[1:], "is an absolute Windows path", fragment,
                                 context, by_name)
        if parts.query:
            doc.diag("info", "FXC009", f"{uri!r}: query '?{parts.query}' ignored", context)
        self.absolute_paths = self.absolute_paths or absolute
        status, loc, display = self._locate(path)
        if by_name and absolute and status in ("missing", "refused"):
            why = ("is outside the asset root (not looked at)" if status == "refused"
                   else "does not exist")
            hit = self._by_name(doc, uri, path, why, context)
            if hit is not None:
                return replace(hit, fragment=fragment)
        if status == "refused":
            doc.diag("error", "FXC007", f"{uri!r} leaves the asset root; refused", context)
        elif status == "bad":
            doc.diag("warning", "FXC009", f"{uri!r} is not a usable path", context)
        elif status == "unnamed":  # found, but no manifest could name it
            doc.diag("warning", "FXC009", f"{uri!r} names {display}, whose name is not UTF-8 "
                     "(the bytes shown as \\xNN); rename it to use it", context)
            status = "bad"
        return _Target(status, loc, display, fragment)

    def _foreign(self, doc: Document, uri: str, display: str, what: str, fragment: str,
                 context: etree._Element | None, by_name: bool) -> _Target:
        """A path on another machine (a drive letter, a network host): not a file here, but
        a file of the same name beside the document may be the one that was meant."""
        if by_name:
            hit = self._by_name(doc, uri, display, f"{what} (it cannot exist here)", context)
            if hit is not None:
                return replace(hit, fragment=fragment)
        doc.diag("info", "FXC009", f"{uri!r} {what}; it cannot exist here", context)
        return _Target("foreign", display=display, fragment=fragment)

    def _by_name(self, doc: Document, uri: str, path: str, why: str,
                 context: etree._Element | None) -> _Target | None:
        """The file named like `path`'s last segment in the document's folder, or in its
        `textures/` or `images/`, found and reported (FXC014); None when there is none.

        Exporters write the absolute path of the machine they ran on while the project
        ships the file beside the document. Only places inside the asset root can match:
        the folder is the document's own and `_locate` refuses whatever a link leads out.
        """
        name = posixpath.basename(path)
        if name in ("", ".", ".."):
            return None
        folder = posixpath.dirname(_unquote_path(urlsplit(doc._uri).path))
        for sub in _BY_NAME_FOLDERS:
            status, loc, display = self._locate(posixpath.join(folder, sub, name))
            if status == "ok" and loc is not None:
                where = f"in the document's {sub}/ folder" if sub else "beside the document"
                doc.diag("warning", "FXC014", f"{uri!r} {why}; using {display}, the file "
                         f"of the same name {where}", context)
                return _Target("ok", loc, display)
        return None

    def _lenient(self, doc: Document, text: str, line: int | None) -> str:
        """Raw OS paths as exporters write them, turned into URIs, with a note that we did."""
        if "\\" in text:
            text = text.replace("\\", "/")
            self._diag("warning", "FXC009", f"backslashes in URI {text!r} read as '/'",
                       doc.display, line)
        m = _FILE_RELATIVE.match(text)
        if m and m.group(1).lower() != "localhost" and not _DRIVE_NETLOC.match(m.group(1)):
            rel = m.group(1) + m.group(2)
            self._diag("warning", "FXC009", f"{text!r} puts a relative path after 'file://';"
                       f" read as {rel!r}", doc.display, line)
            text = rel
        if _DRIVE.match(text):
            text = "file:///" + text
        return text

    # ------------------------------------------------------------------ documents

    def _load_loc(self, loc: _Loc) -> Document | None:
        """Load the document (or archive root document) at `loc`, once per location."""
        if loc in self._docs:
            # loaded before (an earlier input, or a reference): whoever asks again gets the
            # diagnostics of that load again, so that each input's report is whole
            self.diagnostics.extend(self._load_diags.get(loc, ()))
            doc = self._docs[loc]
            if loc in self._parsed:
                self._parsed[loc] = self._parsed.pop(loc)  # most recently used last
            return doc
        self._docs[loc] = None  # a failure is remembered, and so are its diagnostics
        mark = len(self.diagnostics)
        try:
            return self._load_new(loc)
        finally:
            self._load_diags[loc] = tuple(self.diagnostics[mark:])
            self._forget_old()

    def forget_documents(self) -> None:
        """Let every parsed document and archive go, keeping what was found and said
        (`found`, `missing`, `diagnostics`): what `fxc build` needs of a document's own
        Loader once the document is resolved, while the compile goes on."""
        self._docs.clear()
        self._parsed.clear()
        self._archives.clear()

    def _forget_old(self) -> None:
        """Keep the KEEP_DOCUMENTS documents used last, parsed, and let the others go: a
        batch of thousands of inputs must not hold every parse tree (a document asked for
        again is parsed again; failures and diagnostics are remembered, they are small)."""
        while len(self._parsed) > KEEP_DOCUMENTS:
            loc = next(iter(self._parsed))
            del self._parsed[loc], self._docs[loc]
            self._archives.pop(loc, None)

    def _too_big(self, loc: _Loc) -> str | None:
        """Why the document at `loc` is refused before it is read: XML text over the
        document_bytes limit (an archive is bounded by its own limits instead)."""
        limit = self.limits.document_bytes
        name = (loc.members[-1] if loc.members else loc.disk.name).lower()
        size = self.size_of(loc)
        if size <= limit or name.endswith(_ARCHIVE_SUFFIXES):
            return None
        if not loc.members:
            with open(loc.disk, "rb") as f:
                if f.read(4).startswith(_ZIP_MAGIC):
                    return None
        return over("the document", size, "document_bytes", limit)

    def _load_new(self, loc: _Loc) -> Document | None:
        display = self._display(loc)
        try:
            big = self._too_big(loc)
            if big:
                self._diag("error", "FXC015", big, display)
                return None
            data = self._read_loc(loc)
        except _Refuse as exc:
            self._diag("error", "FXC006" if loc.members else "FXC003", str(exc), display)
            return None
        except OSError as exc:
            self._diag("error", "FXC003", f"cannot read: {exc.strerror or exc}", display)
            return None
        name = (loc.members[-1] if loc.members else loc.disk.name).lower()
        if data.startswith(_ZIP_MAGIC) or name.endswith(_ARCHIVE_SUFFIXES):
            member = self._archive_root(loc, data, display)
            doc = None if member is None else self._load_loc(member)
        else:
            doc = self._parse_document(loc, data, display)
        self._docs[loc] = doc
        if doc is not None:
            self._parsed[loc] = None  # an archive's too: the root document it opened
        return doc

    def _archive_root(self, loc: _Loc, data: bytes, display: str) -> _Loc | None:
        """The root document of an archive: manifest.xml's <dae_root>, else the lone .dae."""
        arch = self._archive(loc, data)
        if arch is None:
            return None
        manifest = next((n for n in arch.files if n.lower() == "manifest.xml"), None)
        if manifest is None:
            tops = [n for n in arch.files if "/" not in n and n.lower().endswith(".dae")]
            if len(tops) != 1:
                self._diag("error", "FXC006", f"no manifest.xml and {len(tops)} .dae files at "
                           "the top level; cannot tell which is the root document", display)
                return None
            self._diag("warning", "FXC006", f"no manifest.xml; using the only top-level "
                       f"document {tops[0]}", display)
            return _Loc(loc.disk, (*loc.members, tops[0]))
        mdisplay = f"{display}/{manifest}"
        try:
            root = self._parse(self._read_loc(_Loc(loc.disk, (*loc.members, manifest))),
                               mdisplay)
        except (_Refuse, OSError) as exc:
            self._diag("error", "FXC006", f"cannot read manifest.xml: {exc}", display)
            return None
        if root is None:
            return None
        el = next((e for e in root.iter(etree.Element) if etree.QName(e).localname ==
                   "dae_root"), None)
        text = (el.text or "").strip() if el is not None else ""
        if not text:
            self._diag("error", "FXC006", "manifest.xml has no <dae_root>", mdisplay)
            return None
        parts = urlsplit(urljoin(self._uri(loc) + "/", text.replace("\\", "/")))
        status, target, _ = self._locate(_unquote_path(parts.path)) if parts.scheme == "file" else (
            "bad", None, None)
        if (status != "ok" or target is None or target.disk != loc.disk
                or target.members[:len(loc.members)] != loc.members
                or len(target.members) <= len(loc.members)):
            self._diag("error", "FXC006", f"<dae_root> {text!r} names no document inside the "
                       "archive", mdisplay, el.sourceline if el is not None else None)
            return None
        return target

    def _parse_document(self, loc: _Loc, data: bytes, display: str) -> Document | None:
        root = self._parse(data, display)
        if root is None:
            return None
        qn = etree.QName(root)
        version = NAMESPACES.get(qn.namespace or "")
        if qn.localname != "COLLADA" or version is None:
            self._diag("error", "FXC004", f"root element is <{root.tag}>; expected <COLLADA> "
                       "in a COLLADA 1.4 or 1.5 namespace", display, root.sourceline)
            return None
        attr = root.get("version")
        if attr is None:
            self._diag("warning", "FXC005", f"<COLLADA> has no version attribute; read as "
                       f"{version} by its namespace", display, root.sourceline)
        elif attr.strip() not in _VERSION_ATTRS[version]:
            self._diag("warning", "FXC005", f"version={attr!r} but the namespace is COLLADA "
                       f"{version}'s; read as {version}", display, root.sourceline)
        return Document(self, display, root, loc, qn.namespace or "", version,
                        lines=self._big_lines)

    def _parse(self, data: bytes, display: str) -> etree._Element | None:
        """Parse XML bytes with no DTD, no entities and no network; None after a diagnostic."""
        refusal = _doctype_refusal(data)
        if refusal:
            self._diag("error", "FXC002", refusal, display)
            return None
        # start tags (with comments and PIs) and attributes (every '='): an upper bound of
        # the nodes libxml2 would build, counted at C speed before it builds any
        # (each is one byte of '<' or '=': no more of them than bytes, and a document of
        # fewer bytes than the limit needs no count, the common case)
        tags = (data.count(b"<") - data.count(b"</") + data.count(b"=")
                if len(data) > self.limits.document_nodes else 0)
        if tags > self.limits.document_nodes:
            self._diag("error", "FXC015", f"the document has up to {tags} elements and "
                       "attributes, more than "
                       f"the limit document_nodes={self.limits.document_nodes} (raise "
                       "it with --limit document_nodes=...)", display)
            return None
        attempts: list[str] = []
        parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                                 dtd_validation=False, huge_tree=False, attribute_defaults=False)
        parser.resolvers.add(_RefusingResolver(attempts))
        try:
            root = etree.fromstring(data, parser)
        except etree.XMLSyntaxError as exc:
            line = exc.position[0] if exc.position else exc.lineno
            col = exc.position[1] if exc.position else None
            msg = exc.msg or str(exc)
            if attempts:
                self._diag("error", "FXC002", "external entity or DTD refused", display, line)
            elif exc.code in _ENCODING_ERRORS:
                self._diag("error", "FXC011", f"encoding error: {msg}", display, line)
            else:
                where = f" (column {col})" if col else ""
                self._diag("error", "FXC001", f"malformed XML: {msg}{where}", display, line)
            return None
        except (etree.LxmlError, ValueError) as exc:
            self._diag("error", "FXC001", f"malformed XML: {exc}", display)
            return None
        self._big_lines = _big_lines(root, data) if _past_short_lines(root, data) else {}
        info = root.getroottree().docinfo
        refusal = _dtd_refusal(info, root, attempts)
        if refusal:
            self._diag("error", "FXC002", refusal, display)
            return None
        encoding = (info.encoding or "UTF-8").upper()
        if encoding not in _UTF_NAMES:
            self._diag("warning", "FXC011", f"document is encoded as {info.encoding}; COLLADA "
                       "documents should be UTF-8", display)
        return root


_SHORT_LINE = 65535  # libxml2 keeps a node's line in 16 bits: this value means "look it up"


_TAG = re.compile(rb"<!--.*?-->|<!\[CDATA\[.*?\]\]>|<\?.*?\?>|<!DOCTYPE[^>]*>"
                  rb"|<([A-Za-z_:][^\s/>]*)", re.S)


def _past_short_lines(root: etree._Element, data: bytes) -> bool:
    """Whether an element may start past line 65,535 (then `_big_lines` finds which).

    libxml2 clamps a line to 65,535, never wraps it, and lines grow in document order: so
    the last element's line says it, found in a few steps down the last children (where
    counting the line breaks of every document read its bytes again)."""
    if len(data) < _SHORT_LINE:  # fewer bytes than line breaks it would take
        return False
    el = root
    while (last := next(el.iterchildren(etree.Element, reversed=True), None)) is not None:
        el = last
    return el.sourceline is None or el.sourceline >= _SHORT_LINE


def _big_lines(root: etree._Element, data: bytes) -> dict[etree._Element, int]:
    """The real line of every element past line 65,535 (`Document.line` uses it).

    libxml2 keeps a node's line in 16 bits; past that it guesses from the node's first
    children, five levels deep at most and a line late, so `<library_effects><effect>
    <profile_COMMON>...` written without whitespace all reported 65535 and every
    diagnostic at them said so. The start tags of the raw bytes, in document order, are
    the elements of `root.iter()`, in that order: the line of each is counted there
    (comments, CDATA, PIs and the DOCTYPE skipped). UTF-8 (and ASCII) only: in UTF-16 a
    byte scan cannot find the tags, and such documents keep libxml2's lines.
    """
    if data.startswith((b"\xff\xfe", b"\xfe\xff", b"<\x00", b"\x00<")):
        return {}
    out: dict[etree._Element, int] = {}
    elements = (e for e in root.iter() if isinstance(e.tag, str))
    line, pos = 1, 0
    for m in _TAG.finditer(data):
        if m.group(1) is None:
            continue
        el = next(elements, None)
        if el is None:
            return {}  # the scan and the tree disagree: keep libxml2's lines
        line += data.count(b"\n", pos, m.start())
        pos = m.start()
        if line >= _SHORT_LINE:
            out[el] = line
    return out


class _RefusingResolver(etree.Resolver):
    """Answers every external entity/DTD fetch with nothing, and remembers that one was tried."""

    def __init__(self, attempts: list[str]) -> None:
        super().__init__()
        self.attempts = attempts

    def resolve(self, url: str, pubid: str | None, context: object) -> object:
        self.attempts.append(str(url))
        return self.resolve_string("", context)


#: How the first bytes tell the encoding, UTF-32 before UTF-16 (their BOMs share a prefix).
_SNIFF = (((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff"), "utf-32"),
          ((b"<\x00\x00\x00",), "utf-32-le"), ((b"\x00\x00\x00<",), "utf-32-be"),
          ((b"\xff\xfe", b"\xfe\xff"), "utf-16"), ((b"<\x00",), "utf-16-le"),
          ((b"\x00<",), "utf-16-be"))


def sniff_encoding(data: bytes, default: str = "utf-8-sig") -> str:
    """The encoding the first bytes of `data` announce (a BOM, or `<` in UTF-16/32)."""
    return next((enc for marks, enc in _SNIFF if data.startswith(marks)), default)


_EXTERNAL_ID = re.compile(r"<!DOCTYPE\s+[^\s\[>]+\s+(SYSTEM|PUBLIC)\b")
_INTERNAL_SUBSET = re.compile(r"<!DOCTYPE\s+[^\s\[>]+\s*\[")
_PROLOG_FIRST = 64 * 1024  # bytes of a document decoded for the prolog scan, grown as needed
_PROLOG_MAX = 16 * 1024 * 1024  # a prolog (comments, PIs) longer than this is refused


def _prolog(data: bytes) -> tuple[str, str | None]:
    """The DOCTYPE declaration of the document's prolog, or "" when it has none.

    The prolog (XML declaration, comments, processing instructions, whitespace, at most one
    DOCTYPE) is walked token by token, so a `<!DOCTYPE` inside a comment, a PI or a CDATA
    section is no DOCTYPE, and the scan stops at the root element: only the first bytes are
    decoded, never the whole document (a 500 MB document with one non-ASCII character would
    otherwise cost gigabytes as a Python string). Returns (doctype text, problem).
    """
    encoding = sniff_encoding(data, "utf-8")
    size = _PROLOG_FIRST
    while True:
        text = data[:size].decode(encoding, errors="replace")
        whole = size >= len(data)
        found = _scan_prolog(text.lstrip("\ufeff"), whole)
        if found is not None:
            return found
        if size >= _PROLOG_MAX:
            return "", "the prolog (comments and PIs before the root element) is longer " \
                "than 16 MiB; refused"
        size *= 4


def _scan_prolog(text: str, whole: bool) -> tuple[str, str | None] | None:
    """(doctype, problem) from a prefix of the document, or None when the prefix ends
    before the prolog does (and is not the whole document)."""
    i, n = 0, len(text)
    ends = {"<?": "?>", "<!--": "-->"}
    while True:
        while i < n and text[i] in " \t\r\n":
            i += 1
        if i >= n:
            return None if not whole else ("", None)
        for start, end in ends.items():
            if text.startswith(start, i):
                j = text.find(end, i + len(start))
                if j < 0:
                    return None if not whole else ("", None)  # lxml reports the rest
                i = j + len(end)
                break
        else:
            break
    if not text.startswith("<!DOCTYPE", i):
        return "", None  # the root element (or text lxml will refuse): no DOCTYPE
    j = _doctype_end(text, i)
    if j < 0:
        return None if not whole else (text[i:], None)
    return text[i:j], None


def _doctype_end(text: str, at: int) -> int:
    """Index after the '>' that closes the DOCTYPE at `at` (quotes and [subset] skipped)."""
    quote, depth = "", 0
    for k in range(at + 2, len(text)):
        c = text[k]
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c == "[":
            depth += 1
        elif c == "]":
            depth -= 1
        elif c == ">" and depth <= 0:
            return k + 1
    return -1


def _doctype_refusal(data: bytes) -> str | None:
    """Why a DOCTYPE must be refused before parsing (entities, external DTD), or None.

    Checked on the raw text so that libxml2 never sees an entity it could expand; a DOCTYPE
    that only names the root element is harmless and allowed. An internal subset is refused
    whatever it declares: an ATTLIST default would change the document (a material's name,
    an image's xml:base) without a word in it. After parsing, lxml's own record of the DTD
    is checked too (`_dtd_refusal`), in case this scan and libxml2 ever disagree.
    """
    doctype, problem = _prolog(data)
    if problem or not doctype:
        return problem
    if _EXTERNAL_ID.match(doctype):
        return "DOCTYPE names an external DTD; refused"
    if "<!ENTITY" in doctype:
        return "DOCTYPE declares entities; refused"
    if _INTERNAL_SUBSET.match(doctype) or "[" in doctype:
        return "DOCTYPE has an internal subset (declarations that change the document); refused"
    return None


def _dtd_refusal(info: etree.DocInfo, root: etree._Element, attempts: list[str]) -> str | None:
    """What lxml recorded of a DTD that must not be used, or None: the second lock."""
    dtd = info.internalDTD
    declared = []
    if dtd is not None:
        declared = [*dtd.iterentities(), *dtd.iterelements()]
    if attempts or info.system_url or info.public_id:
        return "DOCTYPE with an external DTD refused"
    if declared or next(root.iter(etree.Entity), None) is not None:  # found by libxml2
        return "DOCTYPE with declarations (entities, elements, attribute defaults) refused"
    return None


def over(what: str, size: int, name: str, limit: int) -> str:
    """The words of a limit refusal: what, how big, which limit and how to raise it."""
    def amount(n: int) -> str:
        return f"{n / MiB:.1f} MiB" if n >= MiB else f"{n} bytes"
    return (f"{what} is {amount(size)}, more than the limit {name}={amount(limit)} "
            f"(raise it with --limit {name}=...)")


def member_name(raw: str) -> str | None:
    """The one normal form of an archive member name, or None for a folder entry.

    Every reader of archives (this module, fxc.render.textures) goes through it, so that
    `./tex/a.png`, `tex\\a.png` and `tex//a.png` all name `tex/a.png` everywhere: a preview
    can never find another member than the one inspect reported. Raises _Refuse for a name
    that is absolute or leaves the archive.
    """
    name = raw.replace("\\", "/")
    if "\x00" in name or name.startswith("/") or re.match(r"^[A-Za-z]:", name):
        raise _Refuse(f"member {raw!r} has an absolute name")
    norm = posixpath.normpath(name)
    if norm == ".." or norm.startswith("../"):
        raise _Refuse(f"member {raw!r} leaves the archive")
    return None if norm == "." or name.endswith("/") else norm


def open_zip(data: bytes, limits: Limits | None = None) -> _Archive:
    """Open and vet a zip held in memory; raises _Refuse for anything unsafe.

    Two members whose names normalise to the same name (`tex\\a.png` and `tex/a.png`)
    refuse the archive: which one a reader gets would depend on the reader.
    """
    lim = limits or current_limits()
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        infos = zf.infolist()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError,
            NotImplementedError) as exc:  # "zip file version 10.9" (a header's version)
        raise _Refuse(f"not a zip archive ({exc})") from None
    if len(infos) > lim.archive_members:
        raise _Refuse(f"{len(infos)} members (more than the limit archive_members="
                      f"{lim.archive_members})")
    files: dict[str, zipfile.ZipInfo] = {}
    total = packed = 0
    for info in infos:
        raw = info.filename
        norm = member_name(raw)
        if stat.S_ISLNK(info.external_attr >> 16):
            raise _Refuse(f"member {raw!r} is a symbolic link")
        if info.file_size > lim.member_bytes:
            raise _Refuse(over(f"member {raw!r}", info.file_size, "member_bytes",
                               lim.member_bytes))
        if info.file_size > RATIO_MIN_BYTES and (
                info.compress_size == 0 or info.file_size / info.compress_size >
                lim.compression_ratio):
            raise _Refuse(f"member {raw!r} is compressed more than {lim.compression_ratio}:1 "
                          "(zip bomb?; limit compression_ratio)")
        total += info.file_size
        packed += info.compress_size
        if total > lim.archive_bytes:
            raise _Refuse(over("the members together", total, "archive_bytes",
                               lim.archive_bytes))
        if norm is None or info.is_dir():
            continue
        if norm in files:
            raise _Refuse(f"members {files[norm].filename!r} and {raw!r} are both {norm!r} "
                          "once their names are normalised; which one is meant is ambiguous")
        files[norm] = info
    if total > RATIO_MIN_BYTES and (packed == 0 or total / packed > lim.compression_ratio):
        raise _Refuse(f"its members are compressed more than {lim.compression_ratio}:1 "
                      "together (many small zip bombs?; limit compression_ratio)")
    return _Archive(zf, files)


# --------------------------------------------------------------------------- roots


# --------------------------------------------------------------------------- SID paths

_INDICES = re.compile(r"^(?P<sid>[^()]+?)(?P<idx>(?:\(\d+\))+)$")
_MEMBER = re.compile(r"^[A-Za-z_][\w\-]*$")


def parse_sid_path(path: str) -> SidPath:
    """Split a SID path (`Camera01/YFOV`, `./here/trans.X`, `here/mat(3)(2)`).

    The first segment is an id, or "." for the current scope; a path with no "/" is a bare
    sid relative to the current scope. The last segment may end in `.MEMBER` (split at its
    last dot) or one or two `(i)` indices. Raises ValueError for a malformed path.
    """
    text = path.strip()
    segments = text.split("/")
    if len(segments) == 1:
        start, sids = ".", segments
    else:
        start, sids = segments[0], segments[1:]
    if not start or not text:
        raise ValueError(f"SID path {path!r} has an empty first segment")
    last = sids[-1]
    member: str | None = None
    indices: tuple[int, ...] = ()
    m = _INDICES.match(last)
    if m:
        indices = tuple(int(i) for i in re.findall(r"\((\d+)\)", m.group("idx")))
        if len(indices) > 2:
            raise ValueError(f"SID path {path!r} has more than two indices")
        last = m.group("sid")
    elif "." in last:
        last, member = last.rsplit(".", 1)
        if not _MEMBER.match(member):
            raise ValueError(f"SID path {path!r} has a bad member selector {member!r}")
    sids = [*sids[:-1], last]
    for sid in sids:
        if not sid or any(c in sid for c in "()") or sid.isspace():
            raise ValueError(f"SID path {path!r} has an empty or malformed segment")
    return SidPath(start, tuple(sids), member, indices)


def find_by_sid(doc: Document, start: etree._Element, sid: str) -> etree._Element | None:
    """The element with `sid` in `start`'s scope, breadth first (shallowest, then first).

    A sid is unique among the descendants of its nearest ancestor with an id or sid, so the
    search does not descend below an element carrying an id or sid of its own (that element
    opens a nested scope); such an element is itself a candidate. `start` is not a candidate.
    """
    queue = deque(start.iterchildren(etree.Element))
    while queue:
        el = queue.popleft()
        if el.get("sid") == sid:
            return el
        if el.get("id") is None and el.get("sid") is None:
            queue.extend(el.iterchildren(etree.Element))
    return None


def resolve_sid_path(doc: Document, path: str, context: etree._Element | None = None,
                     ) -> tuple[etree._Element, SidPath] | None:
    """The element a SID path names, and the parsed path (for its member/indices).

    "." starts at `context`; if the first sid is not in its scope, the enclosing scopes are
    tried outward, since the element holding a relative address is seldom the scope itself.
    A last segment `a.b` that is not sid `a` with member `b` may be the sid `a.b` (NCNames
    allow dots); then the returned path has no member. Failures give FXC013 and None.
    """
    try:
        sp = parse_sid_path(path)
    except ValueError as exc:
        doc.diag("error", "FXC013", str(exc), context)
        return None
    if sp.start == ".":
        if context is None:
            doc.diag("error", "FXC013", f"relative SID path {path!r} without a context element")
            return None
        scopes = [context, *context.iterancestors()]
    else:
        el = doc.by_id(sp.start)
        if el is None:
            doc.diag("error", "FXC013", f"SID path {path!r}: no element with id "
                     f"{sp.start!r}", context)
            return None
        scopes = [el]
    for scope in scopes:
        el, found = scope, True
        for i, sid in enumerate(sp.sids):
            hit = find_by_sid(doc, el, sid)
            if hit is None and i == len(sp.sids) - 1 and sp.member is not None:
                hit = find_by_sid(doc, el, f"{sid}.{sp.member}")
                if hit is not None:
                    sp = replace(sp, sids=(*sp.sids[:-1], f"{sid}.{sp.member}"), member=None)
            if hit is None:
                found = False
                break
            el = hit
        if found:
            return el, sp
    doc.diag("error", "FXC013", f"SID path {path!r} names no element", context)
    return None
