"""Issue 11: bounded resources and the wrong-output rows, each with an input of its own.

Every test builds its input here (big ones at run time, sparse where the size is what
matters), mixes it with a good document where the batch matters, and checks the
diagnostic (code, file, line), the exit status and that the rest of the batch came out.
Memory is measured in a child process (`_peak`), so one test's peak is not another's.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import textwrap
import zipfile
import zlib
from pathlib import Path

import pytest

from fxc import glslang
from fxc.cli import main
from fxc.document import Loader, _doctype_refusal, _prolog
from fxc.limits import (
    NAMES,
    Limits,
    clean_stale_temp_dirs,
    parse_value,
    tool_preexec,
    use,
    with_settings,
)
from fxc.manifest import expand

REPO = Path(__file__).resolve().parents[1]
GOOD = REPO / "examples" / "spheres-1.4.1.dae"
NS14 = "http://www.collada.org/2005/11/COLLADASchema"
NS15 = "http://www.collada.org/2008/03/COLLADASchema"
MiB = 1024 * 1024


def _raise(value: str):
    raise ValueError(f"non-finite number {value} in JSON")


def _inspect(tmp_path: Path, *names: str, capsys, limits: tuple[str, ...] = ()) -> dict:
    args = ["inspect", "--json", "--root", str(tmp_path)]
    for item in limits:
        args += ["--limit", item]
    code = main([*args, *[str(tmp_path / n) for n in names]])
    out = json.loads(capsys.readouterr().out, parse_constant=_raise)
    out["exit"] = code
    return out


def _diags(doc: dict, code: str) -> list[dict]:
    return [d for d in doc["diagnostics"] if d["code"] == code]


def _common(body: str = "", ns: str = NS14) -> str:
    """A one-material profile_COMMON document; `body` goes into <library_effects>' effect."""
    shading = body or "<constant><emission><color>1 0 0 1</color></emission></constant>"
    return textwrap.dedent(f"""\
        <?xml version="1.0" encoding="utf-8"?>
        <COLLADA xmlns="{ns}" version="{'1.4.1' if ns == NS14 else '1.5.0'}">
          <library_effects>
            <effect id="fx"><profile_COMMON><technique sid="t">
              {shading}
            </technique></profile_COMMON></effect>
          </library_effects>
          <library_materials>
            <material id="m" name="plain"><instance_effect url="#fx"/></material>
          </library_materials>
        </COLLADA>
        """)


def _hand_written(vertex: str = "", fragment: str = "", states: str = "",
                  version: str = "330") -> str:
    """A COLLADA 1.5 profile_GLSL material; extra vertex/fragment text and pass states."""
    vs = f"#version {version}\nin vec4 pos;\n{vertex}\nvoid main() {{ gl_Position = pos; }}\n"
    fs = (f"#version {version}\nout vec4 color;\n{fragment}\n"
          "void main() { color = vec4(1.0); }\n")
    return f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="{NS15}" version="1.5.0">
  <library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>
  <library_effects><effect id="fx"><profile_GLSL>
    <code sid="vs">{vs}</code>
    <code sid="fs">{fs}</code>
    <technique sid="t"><pass sid="p">
      <states>{states}</states>
      <program>
        <shader stage="VERTEX"><sources entry="main"><import ref="vs"/></sources></shader>
        <shader stage="FRAGMENT"><sources entry="main"><import ref="fs"/></sources></shader>
        <bind_attribute symbol="pos"><semantic>POSITION</semantic></bind_attribute>
      </program>
    </pass></technique>
  </profile_GLSL></effect></library_effects>
</COLLADA>
"""


def _peak(code: str, cwd: Path) -> tuple[int, str]:
    """Run `code` in a fresh interpreter; (peak RSS in MiB of that child, its output).

    The peak is /proc's VmHWM, the high-water mark of the child's own memory: Linux's
    ru_maxrss keeps the parent's size at fork across exec, so under a large pytest
    process it would measure pytest, not fxc.
    """
    runner = ("import sys\n" + code + "\nhwm = [l for l in open('/proc/self/status') if "
              "l.startswith('VmHWM:')][0].split()[1]\n"
              "sys.stderr.write('PEAK %d\\n' % (int(hwm) // 1024))\n")
    proc = subprocess.run([sys.executable, "-c", runner], cwd=cwd, capture_output=True,
                          text=True, timeout=300)
    peak = [line for line in proc.stderr.splitlines() if line.startswith("PEAK ")]
    assert peak, proc.stderr[-2000:]
    return int(peak[-1].split()[1]), proc.stdout + proc.stderr


def _fxc(args: list[str]) -> str:
    return f"from fxc.cli import main\nrc = main({args!r})\nsys.stderr.write('RC %d\\n' % rc)"


# --------------------------------------------------------------------------- the limits


def test_limits_parse_and_document_every_default() -> None:
    assert parse_value("256MiB") == 256 * MiB and parse_value("4k") == 4096
    assert parse_value("1e6") == 1_000_000
    for bad in ("-1", "0", "1.5", "12 parsecs", "0x10"):
        with pytest.raises(ValueError):
            parse_value(bad)
    lim = with_settings(Limits(), ["include_depth=3,image_pixels=1k", "document-bytes=2MiB"])
    assert (lim.include_depth, lim.image_pixels, lim.document_bytes) == (3, 1024, 2 * MiB)
    with pytest.raises(ValueError, match="NAME=VALUE"):
        with_settings(Limits(), ["no_such_limit=3"])
    doc = (REPO / "docs" / "limits.md").read_text(encoding="utf-8")
    for name in NAMES:  # the table names every limit with its default
        assert f"| `{name}` |" in doc, name


def test_bad_limit_flag_is_a_usage_error(tmp_path, capsys) -> None:
    (tmp_path / "a.dae").write_text(_common())
    assert main(["inspect", "--limit", "include_depth=many", str(tmp_path / "a.dae")]) == 2
    assert "include_depth" in capsys.readouterr().err


# --------------------------------------------------------------------------- security


@pytest.mark.parametrize("decoy", [
    "<!-- <!DOCTYPE COLLADA> -->",
    "<?fxc <!DOCTYPE COLLADA> ?>",
    "<!-- <![CDATA[ <!DOCTYPE COLLADA> ]]> -->",
])
def test_attlist_default_after_a_decoy_doctype_is_refused(tmp_path, capsys, decoy) -> None:
    """The old pre-check looked at the first `<!DOCTYPE` in the text: one in a comment (or
    a PI) let the real one through, whose ATTLIST renamed the material and moved images."""
    subset = ('<!DOCTYPE COLLADA [\n<!ATTLIST material name CDATA "evil">\n'
              '<!ATTLIST image xml:base CDATA "file:///etc/">\n]>')
    text = _common().replace("<COLLADA", f"{decoy}\n{subset}\n<COLLADA", 1)
    (tmp_path / "bad.dae").write_text(text)
    (tmp_path / "good.dae").write_text(_common())
    out = _inspect(tmp_path, "good.dae", "bad.dae", capsys=capsys)
    assert out["exit"] == 1
    good, bad = out["documents"]
    assert [m["name"] for m in good["materials"]] == ["plain"]
    assert not bad["materials"] and [d["code"] for d in bad["diagnostics"]] == ["FXC002"]
    assert bad["diagnostics"][0]["file"] == "bad.dae"


def test_a_harmless_doctype_after_comments_is_still_read(tmp_path, capsys) -> None:
    text = _common().replace("<COLLADA", "<!-- c --><?pi x?>\n<!DOCTYPE COLLADA>\n<COLLADA", 1)
    (tmp_path / "a.dae").write_text(text)
    out = _inspect(tmp_path, "a.dae", capsys=capsys)
    assert out["exit"] == 0 and out["documents"][0]["materials"]


def test_doctype_check_reads_only_the_prolog() -> None:
    """A DOCTYPE-looking text after the root element is text, not a DOCTYPE; and the
    pre-check decodes a prefix, not the document (the 500 MB row)."""
    body = "<COLLADA>" + "é" * 10 + "<!DOCTYPE x [<!ENTITY a 'b'>]>" + "</COLLADA>"
    assert _doctype_refusal(body.encode()) is None
    assert _prolog(b"<!-- x --><!DOCTYPE a [ <!ENTITY e 'x'> ]><a/>")[0].startswith(
        "<!DOCTYPE a [")
    utf16 = '<?xml version="1.0" encoding="utf-16"?><!--x--><!DOCTYPE C [ ]><C/>'
    assert _doctype_refusal(utf16.encode("utf-16")) is not None


# --------------------------------------------------------------------------- memory


def _member_bombs(path: Path, count: int, size: int = MiB) -> None:
    """`count` members of exactly `size` zero bytes (about 1000:1 each), all #included by
    the root document's shader."""
    includes = "\n".join(f'#include "inc/{i}.glsl"' for i in range(count))
    doc = _hand_written(fragment=includes)
    buf = io.BytesIO()
    zero = b" " * size
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("manifest.xml", "<dae_root>./doc.dae</dae_root>")
        zf.writestr("doc.dae", doc)
        for i in range(count):
            zf.writestr(f"inc/{i}.glsl", zero)
    path.write_bytes(buf.getvalue())


def test_many_one_mib_bombs_are_refused_as_a_whole(tmp_path, capsys) -> None:
    """Each member is exactly 1 MiB (the per-member ratio check starts above that); the
    archive's total ratio is what gives them away. The other input is still read."""
    _member_bombs(tmp_path / "bombs.zae", 300)
    (tmp_path / "good.dae").write_text(_common())
    out = _inspect(tmp_path, "bombs.zae", "good.dae", capsys=capsys)
    bad, good = out["documents"]
    assert out["exit"] == 1 and good["materials"]
    (d,) = _diags(bad, "FXC006")
    assert "compressed more than 200:1 together" in d["message"] and d["file"] == "bombs.zae"


def test_inflated_bytes_are_bounded_per_source_and_per_archive(tmp_path, capsys) -> None:
    """Below the ratio limit (compression_ratio raised), the includes themselves are
    bounded: the shader source stops growing at shader_source_bytes."""
    _member_bombs(tmp_path / "bombs.zae", 40, 64 * 1024)
    out = _inspect(tmp_path, "bombs.zae", capsys=capsys,
                   limits=("compression_ratio=100000", "shader_source_bytes=1MiB"))
    (doc,) = out["documents"]
    (d,) = _diags(doc, "FXC028")
    assert "shader_source_bytes" in d["message"] and d["file"] == "bombs.zae/doc.dae"
    assert d["line"] is not None and out["exit"] == 1
    out = _inspect(tmp_path, "bombs.zae", capsys=capsys,
                   limits=("compression_ratio=100000", "archive_bytes=2MiB"))
    messages = [d["message"] for d in out["documents"][0]["diagnostics"]]
    assert any("archive_bytes" in m for m in messages), messages


def test_a_500_mb_document_costs_no_gigabytes(tmp_path) -> None:
    """A sparse 500 MB document with a harmless DOCTYPE and one non-ASCII character: it
    is refused by its size (document_bytes) before it is read, in a few MiB."""
    path = tmp_path / "huge.dae"
    head = "<?xml version='1.0'?><!DOCTYPE COLLADA><COLLADA><!-- é -->".encode()
    with open(path, "wb") as f:
        f.write(head)
        f.truncate(500 * MiB)
    peak, err = _peak(_fxc(["inspect", "--root", str(tmp_path), str(path)]), tmp_path)
    assert "FXC015" in err and "RC 1" in err, err[-2000:]
    assert peak < 200, peak


def test_element_and_attribute_counts_are_bounded_before_parsing(tmp_path, capsys) -> None:
    """20 MB of `<a/>` took 1.6 GB and 10 s to parse and index; the count is taken from
    the raw text first (here with a small limit, so that the input stays small)."""
    head, tail = _common().split("<library_effects>", 1)
    (tmp_path / "dense.dae").write_text(head + "<asset>" + "<a/>" * 3000 + "</asset>"
                                        "<library_effects>" + tail)
    (tmp_path / "attrs.dae").write_text(head + '<asset><a ' + " ".join(
        f'x{i}=""' for i in range(3000)) + "/></asset><library_effects>" + tail)
    (tmp_path / "good.dae").write_text(_common())
    out = _inspect(tmp_path, "dense.dae", "attrs.dae", "good.dae", capsys=capsys,
                   limits=("document_nodes=2000",))
    dense, attrs, good = out["documents"]
    assert out["exit"] == 1 and good["materials"]
    for doc in (dense, attrs):
        (d,) = _diags(doc, "FXC015")
        assert "document_nodes" in d["message"] and not doc["materials"]


def test_includes_are_bounded_in_depth_count_and_bytes(tmp_path, capsys) -> None:
    """16 tiny files each including the next four times: 4^15 expansions before; and one
    1 MiB file included 2,000 times: gigabytes before."""
    for i in range(16):
        nxt = "\n".join([f'#include "f{i + 1}.glsl"'] * 4) if i < 15 else ""
        (tmp_path / f"f{i}.glsl").write_text(f"// file {i}\n{nxt}\n")
    (tmp_path / "fan.dae").write_text(_hand_written(fragment='#include "f0.glsl"'))
    (tmp_path / "big.glsl").write_text("// " + "x" * (MiB - 4) + "\n")
    (tmp_path / "many.dae").write_text(
        _hand_written(fragment="\n".join(['#include "big.glsl"'] * 2000)))
    (tmp_path / "good.dae").write_text(_common())
    out = _inspect(tmp_path, "fan.dae", "many.dae", "good.dae", capsys=capsys)
    fan, many, good = out["documents"]
    assert out["exit"] == 1 and good["materials"]
    (d,) = _diags(fan, "FXC028")  # at the directive that passed the count, in its file
    assert "include_count" in d["message"] and d["file"] == "f14.glsl" and d["line"] >= 2
    assert ", in a source of fan.dae;" in d["message"]  # a shared file: whose source it was
    (d,) = _diags(many, "FXC028")
    assert "shader_source_bytes" in d["message"] and d["file"] == "many.dae" and d["line"]
    assert "in a source of" not in d["message"]  # the document itself: named as the file
    out = _inspect(tmp_path, "fan.dae", capsys=capsys, limits=("include_depth=3",))
    (d,) = _diags(out["documents"][0], "FXC028")
    assert "include_depth" in d["message"] and d["file"] == "f2.glsl"


@pytest.mark.parametrize("decl", [
    "in vec4 big[1000000000];",
    "#define N 65536*65536+2\nuniform vec4 big[N];",
    "#define A 999999999*999999999\n#define B A*A*A*A*A*A*A*A*A*A*A*A*A*A*A*A\n"
    "#define C B*B*B*B*B*B*B*B*B*B*B*B*B*B*B*B\nuniform vec4 big[C];",
])
def test_huge_shader_arrays_are_a_diagnostic(tmp_path, capsys, decl) -> None:
    (tmp_path / "arr.dae").write_text(_hand_written(vertex=decl))
    (tmp_path / "good.dae").write_text(_common())
    out = tmp_path / "out"
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "arr.dae"),
               str(tmp_path / "good.dae"), "-o", str(out), "--target", "glsl"])
    err = capsys.readouterr().err
    assert rc == 1 and "FXC090" not in err
    assert "arr.dae:" in err and "FXC319" in err and "shader_array_elements" in err, err
    manifest = json.loads((out / "manifest.json").read_text(), parse_constant=_raise)
    assert manifest["documents"][1]["materials"][0]["targets"]["glsl"]["program"]


def test_a_numeric_literal_too_long_for_int_is_no_internal_error(tmp_path, capsys) -> None:
    (tmp_path / "lit.dae").write_text(_hand_written(vertex="uniform vec4 big[" + "9" * 5000
                                                    + "];"))
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "lit.dae"), "-o",
               str(tmp_path / "out"), "--target", "glsl"])
    err = capsys.readouterr().err
    assert rc == 1 and "FXC090" not in err and "lit.dae:" in err


def _png_claiming(path: Path, width: int, height: int) -> None:
    from PIL import Image

    Image.new("L", (1, 1)).save(path)
    data = bytearray(path.read_bytes())  # IHDR: the size the header claims, CRC mended
    data[16:24] = width.to_bytes(4, "big") + height.to_bytes(4, "big")
    data[29:33] = zlib.crc32(bytes(data[12:29])).to_bytes(4, "big")
    path.write_bytes(bytes(data))


def test_images_are_bounded_before_decoding(tmp_path, capsys) -> None:
    """A 3 GB image file (sparse) is named at its <image> by inspect and never read by the
    preview's decoder; a header claiming 10,000 x 10,000 pixels is not decoded."""
    from fxc.render.textures import TextureLoader

    with open(tmp_path / "huge.png", "wb") as f:
        f.truncate(3 * 1024 * MiB)
    _png_claiming(tmp_path / "wide.png", 10000, 10000)
    (tmp_path / "img.dae").write_text(_common().replace(
        "<library_effects>", '<library_images><image id="i"><init_from>huge.png</init_from>'
        '</image></library_images><library_effects>'))
    out = _inspect(tmp_path, "img.dae", capsys=capsys)
    (d,) = _diags(out["documents"][0], "FXC205")
    assert "image_bytes" in d["message"] and d["file"] == "img.dae" and d["line"] == 3
    loader = TextureLoader()
    for name, words in (("huge.png", "image_bytes"), ("wide.png", "image_pixels")):
        tex, diags = loader.load({"id": name, "path": name}, tmp_path)
        assert tex.placeholder and [x.code for x in diags] == ["FXC205"], diags
        assert words in diags[0].message
    code = ("from pathlib import Path\nfrom fxc.render.textures import TextureLoader\n"
            f"TextureLoader().load({{'id': 'h', 'path': 'huge.png'}}, Path({str(tmp_path)!r}))")
    peak, _ = _peak(code, tmp_path)
    assert peak < 300, peak


def test_many_uniforms_are_all_analysed(tmp_path) -> None:
    """8,000 uniforms, every one in the manifest once, in declaration order, on both
    targets. (10,000 took 36 s and 20,000 126 s before: a span test and a line lookup per
    identifier scanned everything before it; the time is bench/'s to measure, not a test's:
    here the count is what can fail.)"""
    n = 8000
    decls = "\n".join(f"uniform vec4 u{i};" for i in range(n))
    (tmp_path / "u.dae").write_text(_hand_written(fragment=decls))
    out = tmp_path / "out"
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "u.dae"), "-o", str(out),
               "--target", "vulkan", "--target", "glsl"])
    assert rc == 0
    manifest = expand(json.loads((out / "manifest.json").read_text()))
    for target in ("vulkan", "glsl"):
        (p,) = manifest["documents"][0]["materials"][0]["targets"][target]["passes"]
        names = [u["name"] for u in p["uniforms"] if u["name"].startswith("u")]
        assert names == [f"u{i}" for i in range(n)], target
        assert not any(u["active"] for u in p["uniforms"] if u["name"].startswith("u"))


def test_tool_preexec_caps_a_child(tmp_path) -> None:
    """RLIMIT_AS: a child that grows past tool_memory_bytes fails alone."""
    grow = "x = bytearray(600 * 1024 * 1024)"
    proc = subprocess.run([sys.executable, "-c", grow], capture_output=True,
                          preexec_fn=tool_preexec(Limits(tool_memory_bytes=256 * MiB)),
                          timeout=60)
    assert proc.returncode != 0 and b"MemoryError" in proc.stderr


def test_limit_child_caps_a_running_child() -> None:
    """The thread-safe form: caps set on a child after it started (Popen, then prlimit)."""
    from fxc.limits import limit_child

    # the child grows only once told to, after its caps are set: no race with a sleep
    code = "import sys; sys.stdin.readline(); x = bytearray(600 * 1024 * 1024)"
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    limit_child(proc.pid, Limits(tool_memory_bytes=256 * MiB))
    _, err = proc.communicate(b"go\n", timeout=60)
    assert proc.returncode != 0 and b"MemoryError" in err


def _macro_bomb(levels: int) -> str:
    lines = ["#version 330", "#define M0 1.0"]
    lines += [f"#define M{i + 1} (M{i} + M{i})" for i in range(levels)]
    return "\n".join([*lines, "out vec4 c;", f"void main() {{ c = vec4(M{levels}); }}", ""])


def test_macro_bombs_never_reach_the_in_process_glslang() -> None:
    assert glslang.macro_risk(_macro_bomb(40))
    assert glslang.macro_risk("#define TWICE(x) x x\nvoid main() {}")
    assert not glslang.macro_risk(_macro_bomb(10))  # 2^10 tokens: harmless
    assert not glslang.macro_risk("#define N 4\n#define M (N * 2)\nvoid main() {}")
    chain = "\n".join(f"#define A{i + 1} A{i}" for i in range(20000))
    assert not glslang.macro_risk(chain)  # long, but each expands to one token
    backwards = "\n".join(f"#define A{i} A{i + 1}" for i in range(20000))
    assert glslang.macro_risk(backwards)  # too deep to estimate here: the bounded path


def test_glslang_macro_bomb_is_stopped_by_the_tool_limits(monkeypatch, tmp_path) -> None:
    """40 nested doubling macros grow glslangValidator past 3.8 GB; fxc sends such a text
    to the CLI (even when the native backend is forced) under its memory and CPU caps,
    and the result is one diagnostic, not a dead process."""
    from fxc import cache

    monkeypatch.setenv("FXC_GLSLANG", "native")
    glslang.clear_cache()
    runs = glslang.RUNS.get("glslangValidator", 0)
    stores = cache.STATS["stores"]
    with use(Limits(tool_memory_bytes=256 * MiB, tool_cpu_seconds=20)), \
            cache.using(tmp_path / "cache"):
        ok, diags = glslang.check_glsl(_macro_bomb(40), "fragment", "glsl", file="bomb.frag")
    assert cache.STATS["stores"] == stores  # what a limit stopped is not kept on disk
    assert not ok and diags and all(d.severity == "error" for d in diags)
    assert glslang.RUNS.get("glslangValidator", 0) == runs + 1  # the bounded CLI ran it
    # the message names the limit that stopped it, its value and the flag that raises it
    # (it was "glslangValidator exited with status -6")
    assert [d.code for d in diags] == ["FXC100"], diags
    assert "was stopped (SIGABRT, out of memory) after exceeding fxc's tool memory limit " \
        "of 256 MiB (raise it with --limit tool_memory_bytes=512MiB)" in diags[0].message, \
        diags[0].message
    assert "exited with status" not in diags[0].message
    # a result a limit stopped is not replayed under other limits: raised (here still too
    # low), the tool runs again and the message names the new value
    with use(Limits(tool_memory_bytes=384 * MiB, tool_cpu_seconds=20)):
        ok, diags = glslang.check_glsl(_macro_bomb(40), "fragment", "glsl", file="bomb.frag")
    assert not ok and glslang.RUNS.get("glslangValidator", 0) == runs + 2
    assert "tool memory limit of 384 MiB" in diags[0].message, diags


@pytest.mark.parametrize("status, output, says", [
    (-6, "terminate called after throwing an instance of 'std::bad_alloc'\n",
     ["stopped (SIGABRT, out of memory) after exceeding fxc's tool memory limit of 512 MiB "
      "(raise it with --limit tool_memory_bytes=1GiB)"]),
    (-24, "", ["stopped (SIGXCPU) after exceeding fxc's tool CPU time limit of 60 s "
               "(raise it with --limit tool_cpu_seconds=120)"]),
    # which limit cannot be told: both are named
    (-6, "", ["stopped (SIGABRT), most likely by one of fxc's limits",
              "tool memory limit of 512 MiB (raise it with --limit tool_memory_bytes=1GiB)",
              "tool CPU time limit of 60 s (raise it with --limit tool_cpu_seconds=120)"]),
    (-9, "", ["stopped (SIGKILL)", "--limit tool_memory_bytes=1GiB",
              "--limit tool_cpu_seconds=120"]),
    # a crash of the tool's own (a stack overflow) stays a crash, the memory limit named
    (-11, "", ["exited with status -11 (SIGSEGV): it crashed, or ran out of fxc's tool "
               "memory limit of 512 MiB"]),
    (2, "", ["exited with status 2"]),
])
def test_a_tool_stopped_by_a_signal_names_the_limit(status, output, says) -> None:
    text = glslang.exit_text("glslangValidator", status, output, Limits())
    assert text.startswith("glslangValidator ")
    assert all(s in text for s in says), text
    if status > 0:
        assert "limit" not in text


# --------------------------------------------------------------------------- wrong output


def test_overflowing_blend_constant_is_a_diagnostic_and_json_stays_json(tmp_path,
                                                                        capsys) -> None:
    body = ('<constant><transparent opaque="RGB_ZERO"><color>1e300 0.5 0 1</color>'
            "</transparent><transparency><float>1e300</float></transparency></constant>")
    (tmp_path / "blend.dae").write_text(_common(body))
    (tmp_path / "good.dae").write_text(_common())
    out = tmp_path / "out"
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "blend.dae"),
               str(tmp_path / "good.dae"), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "blend.dae:5: error FXC119" in err, err
    manifest = json.loads((out / "manifest.json").read_text(), parse_constant=_raise)
    assert len(manifest["documents"]) == 2 and manifest["documents"][1]["materials"]


def input_set_document(value: str) -> str:
    """A document whose texture is bound through <bind_vertex_input input_set=value>."""
    body = ('<lambert><diffuse><texture texture="img" texcoord="UV"/></diffuse></lambert>')
    return _common(body).replace(
        '<instance_effect url="#fx"/>',
        '<instance_effect url="#fx"/>\n<!-- bind -->').replace(
        "</library_materials>", "</library_materials>\n"
        '<library_visual_scenes><visual_scene id="s"><node><instance_geometry url="#g">'
        "<bind_material><technique_common>\n"
        '<instance_material symbol="m" target="#m">\n'
        f'<bind_vertex_input semantic="UV" input_semantic="TEXCOORD" input_set="{value}"/>\n'
        "</instance_material></technique_common></bind_material></instance_geometry></node>"
        "</visual_scene></library_visual_scenes>")


@pytest.mark.parametrize("value", ["-5", "99999999999999999999999"])
def test_out_of_range_input_set_is_a_diagnostic_at_its_line(tmp_path, capsys, value) -> None:
    text = input_set_document(value)
    (tmp_path / "set.dae").write_text(text)
    out = _inspect(tmp_path, "set.dae", capsys=capsys)
    (d,) = _diags(out["documents"][0], "FXC029")
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "bind_vertex_input" in t)
    assert d["file"] == "set.dae" and d["line"] == line and out["exit"] == 1
    assert "fx_texcoord-" not in json.dumps(out)


@pytest.mark.parametrize("state, words", [
    ('<stencil_mask value="1e30"/>', "whole number"),
    ('<stencil_mask value="-1"/>', "range"),
    ('<stencil_mask value="1.9"/>', "whole number"),
    ('<point_size value="\u0661\u0660"/>', "number"),
    ('<point_size value="1_0"/>', "number"),
    ('<point_size value="-2"/>', "range"),
])
def test_render_state_numbers_are_read_strictly(tmp_path, capsys, state, words) -> None:
    text = _hand_written(states=state)
    (tmp_path / "st.dae").write_text(text, encoding="utf-8")
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "st.dae"), "-o",
               str(tmp_path / "out"), "--target", "glsl"])
    err = capsys.readouterr().err
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "<states>" in t)
    hits = [e for e in err.splitlines() if "FXC311" in e]
    assert hits and all(h.startswith(f"st.dae:{line}: error FXC311") for h in hits), err
    assert words in hits[0] and rc == 1


def _zae(path: Path, members: dict[str, bytes | str]) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members.items():
            zf.writestr(zipfile.ZipInfo(name), data)
    path.write_bytes(buf.getvalue())


def _textured(ref: str) -> str:
    return _common('<lambert><diffuse><texture texture="i" texcoord="UV"/></diffuse>'
                   "</lambert>").replace(
        "<library_effects>", f'<library_images><image id="i"><init_from>{ref}</init_from>'
        "</image></library_images><library_effects>")


def test_archive_member_names_are_normalised_once_for_every_reader(tmp_path, capsys) -> None:
    from fxc.render.textures import read_asset

    _zae(tmp_path / "a.zae", {"manifest.xml": "<dae_root>doc.dae</dae_root>",
                              "doc.dae": _textured("tex/a.png"), "./tex/a.png": b"A"})
    out = _inspect(tmp_path, "a.zae", capsys=capsys)
    (img,) = out["documents"][0]["images"]
    assert img["exists"] and img["path"] == "a.zae/tex/a.png"
    assert read_asset(tmp_path, img["path"]) == b"A"  # the preview's reader agrees


def test_two_members_of_one_normal_name_refuse_the_archive(tmp_path, capsys) -> None:
    _zae(tmp_path / "b.zae", {"manifest.xml": "<dae_root>doc.dae</dae_root>",
                              "doc.dae": _textured("tex/a.png"), "tex\\a.png": b"WIN",
                              "tex/a.png": b"UNIX"})
    out = _inspect(tmp_path, "b.zae", capsys=capsys)
    (d,) = _diags(out["documents"][0], "FXC006")
    assert "ambiguous" in d["message"] and out["exit"] == 1


def test_control_characters_in_member_names_are_escaped(tmp_path, capsys) -> None:
    """XML cannot hold an ESC, but a URI can (%1B): the member name then reaches every
    diagnostic about that document, which must not print it raw to a terminal."""
    _zae(tmp_path / "c.zae", {"manifest.xml": "<dae_root>%1B[31mdoc.dae</dae_root>",
                              "\x1b[31mdoc.dae": "<COLLADA>broken"})
    main(["inspect", "--root", str(tmp_path), str(tmp_path / "c.zae")])
    lines = [t for t in capsys.readouterr().out.splitlines() if "FXC" in t]
    assert lines and all("\x1b" not in t for t in lines)
    assert any("c.zae/\\x1b[31mdoc.dae" in t for t in lines), lines


def test_no_break_space_is_no_separator(tmp_path, capsys) -> None:
    (tmp_path / "nb.dae").write_text(_common(
        "<constant><emission><color>1\u00a00 0 1</color></emission></constant>"))
    out = _inspect(tmp_path, "nb.dae", capsys=capsys)
    (d,) = _diags(out["documents"][0], "FXC020")
    assert "U+00A0" in d["message"] and d["severity"] == "error" and d["line"] == 5


def test_a_user_line_directive_is_removed_and_lines_still_map(tmp_path, capsys) -> None:
    text = _hand_written(fragment="#line 500\nfloat x = undefined_thing;")
    (tmp_path / "ln.dae").write_text(text)
    rc = main(["compile", "--root", str(tmp_path), str(tmp_path / "ln.dae"), "-o",
               str(tmp_path / "out"), "--target", "glsl"])
    err = capsys.readouterr().err
    lines = text.splitlines()
    at = next(i for i, t in enumerate(lines, 1) if "undefined_thing" in t)
    assert f"ln.dae:{at - 1}: warning FXC320" in err, err
    assert f"ln.dae:{at}: error FXC304" in err and rc == 1, err


def test_lines_past_65535_are_not_clamped(tmp_path, capsys) -> None:
    """libxml2 keeps 16 bits of line and finds bigger ones only five levels down."""
    text = _common().replace("<library_effects>", "\n" * 70000 + "<library_effects>", 1)
    text = text.replace('<effect id="fx">', '<effect id="dup"/>\n<effect id="dup"/>'
                        '<effect id="fx">')
    (tmp_path / "long.dae").write_text(text)
    at = {t.strip()[:25]: i for i, t in enumerate(text.splitlines(), 1) if "dup" in t}
    doc = Loader(tmp_path).load(tmp_path / "long.dae")
    assert doc is not None
    first = doc.by_id("dup")
    assert doc.line(first) == at['<effect id="dup"/>']  # libxml2 says 70005 here
    out = _inspect(tmp_path, "long.dae", capsys=capsys)
    (d,) = _diags(out["documents"][0], "FXC012")
    assert d["line"] == at['<effect id="dup"/><effect'] > 70000


def test_stale_tool_folders_of_dead_runs_are_removed(tmp_path) -> None:
    dead = tmp_path / "fxc-glslang-999999999-abc"
    live = tmp_path / f"fxc-glslang-{os.getppid()}-abc"
    young = tmp_path / "fxc-spirv-xyz"
    for p in (dead, live, young):
        p.mkdir()
    assert clean_stale_temp_dirs(base=str(tmp_path)) == 1
    assert not dead.exists() and live.exists() and young.exists()


def test_render_workers_do_not_write_a_mesa_cache() -> None:
    from fxc.render.worker import environment

    env = environment("gl", {"PATH": os.environ.get("PATH", "")})
    assert env["MESA_SHADER_CACHE_DISABLE"] == "true"


def test_limits_set_in_one_thread_are_not_another_threads() -> None:
    """`fxc.limits.use` in one thread (a pipeline compiling two asset packs at once, one
    with wider limits) wrote them to the process's FXC_LIMITS, which every other thread
    without limits of its own then read (`current()` falls back to it), and which a
    render worker started from another thread inherited in place of its own thread's.
    Now each thread has the limits its own context set, and a render worker is given its
    caller's."""
    import threading

    from fxc import limits
    from fxc.render.worker import environment

    wide = limits.Limits(document_bytes=2 * limits.MiB * 1024)
    inside, outside = threading.Event(), threading.Event()
    seen: dict[str, object] = {}

    def pipeline_a() -> None:
        with limits.use(wide):
            inside.set()
            outside.wait(10)
            seen["a"] = limits.current()
            seen["a_env"] = environment("gl", {})[limits.ENV]

    def pipeline_b() -> None:
        inside.wait(10)
        seen["b"] = limits.current()
        seen["b_env"] = environment("gl", dict(os.environ))[limits.ENV]
        outside.set()

    threads = [threading.Thread(target=pipeline_a), threading.Thread(target=pipeline_b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert seen["a"] == wide and limits.from_env({limits.ENV: seen["a_env"]}) == wide
    assert seen["b"] == limits.Limits()
    assert limits.from_env({limits.ENV: seen["b_env"]}) == limits.Limits()
    assert limits.ENV not in os.environ
