"""Which documents a build worker gets (fxc.build.shares): ranges of similar documents.

The unit tests pin the scheduling rules; the corpus test checks, with real workers, what
the rules are for: on the conformance suite, whose 1.4.1 and 1.5 trees hold every case
twice, two workers together compile few more programs than one process does.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from corpus import corpus_dir
from fxc.build import Stale
from fxc.build.shares import MAX_CHUNK, Shares, locality_key


def _stale(*rels: str) -> list[Stale]:
    return [Stale(k, Path(rel), rel, f"/{rel}") for k, rel in enumerate(rels)]


def _drain(shares: Shares, slots: int, order: list[int]) -> dict[int, list[str]]:
    """Take until nothing is left, the slots asking in `order` (then round and round)."""
    got: dict[int, list[str]] = {slot: [] for slot in range(slots)}
    i = 0
    while (chunk := shares.take(order[i % len(order)], slots)) is not None:
        got[order[i % len(order)]] += [s.rel for s in chunk]
        i += 1
    return got


def test_documents_of_one_name_are_neighbours_then_by_path() -> None:
    docs = _stale("v1/b.dae", "v2/A.dae", "v1/a.dae", "v2/b.dae")
    assert [s.rel for s in sorted(docs, key=locality_key)] == [
        "v1/a.dae", "v2/A.dae", "v1/b.dae", "v2/b.dae"]


def test_each_slot_takes_its_own_range_from_the_front() -> None:
    names = [f"{v}/doc{i}.dae" for v in ("v1", "v2") for i in range(4)]
    shares = Shares(_stale(*names), 2)
    got = _drain(shares, 2, [0, 1])
    # slot 0 the first half of the locality order, slot 1 the second: both versions of
    # a document go to one worker (turns from one queue gave each worker both halves)
    assert got == {0: ["v1/doc0.dae", "v2/doc0.dae", "v1/doc1.dae", "v2/doc1.dae"],
                   1: ["v1/doc2.dae", "v2/doc2.dae", "v1/doc3.dae", "v2/doc3.dae"]}


def test_a_slot_whose_range_is_done_takes_from_the_back_of_the_longest() -> None:
    names = [f"d{i:02}.dae" for i in range(12)]
    shares = Shares(_stale(*names), 3)  # ranges d00-d03, d04-d07, d08-d11
    got = _drain(shares, 3, [0])  # only slot 0 asks: the others' workers never started
    taken = got[0]
    assert sorted(taken) == names  # every document once
    assert taken[:4] == names[:4]  # its own range first, in order
    # then one at a time (what is left is small) from the back of the longest other
    # range, so its owner, if it comes, still finds its range's front where it was
    assert taken[4:] == ["d07.dae", "d11.dae", "d06.dae", "d10.dae",
                         "d05.dae", "d09.dae", "d04.dae", "d08.dae"]
    assert shares.take(0, 3) is None and len(shares) == 0


def test_stolen_chunks_keep_their_order() -> None:
    names = [f"d{i:03}.dae" for i in range(200)]
    shares = Shares(_stale(*names), 2)
    got = _drain(shares, 2, [1, 1, 1, 1, 1, 1, 0])  # slot 1 asks six times as often
    assert sorted(got[0] + got[1]) == names
    stolen = [rel for rel in got[1] if rel < "d100.dae"]
    assert stolen, "slot 1 finished first and should have helped slot 0"
    # slot 0 went on from its range's front, slot 1 came from its back: they meet, and
    # slot 0's documents stay one run
    assert got[0] == sorted(got[0]) and got[0][0] == "d000.dae"
    assert max(got[0]) < min(stolen)


def test_chunks_shrink_toward_the_end() -> None:
    shares = Shares(_stale(*[f"d{i:03}.dae" for i in range(400)]), 2)
    sizes = []
    while (chunk := shares.take(len(sizes) % 2, 2)) is not None:
        sizes.append(len(chunk))
    assert sizes[0] == MAX_CHUNK and sizes[-1] == 1
    assert sizes == sorted(sizes, reverse=True)


def test_given_back_comes_first_and_left_is_in_input_order() -> None:
    docs = _stale("a.dae", "b.dae", "c.dae", "d.dae")
    shares = Shares(docs, 1)
    first = shares.take(0, 1)
    assert [s.rel for s in first] == ["a.dae"]
    shares.give_back(0, first)  # its worker died before it built it
    assert [s.k for s in shares.take(0, 1)] == [0]
    shares.give_back(0, docs[:1])
    assert [s.k for s in shares.left()] == [0, 1, 2, 3]


def _compiled(out: Path, jobs: int) -> int:
    # a fresh `fxc` each: this process's glslang results (other tests') would be a cache
    proc = subprocess.run([sys.executable, "-m", "fxc", "build", str(corpus_dir()), "-o",
                           str(out), "--no-cache", "-j", str(jobs)], cwd=out.parent,
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = proc.stderr.splitlines()[-1]
    return int(re.search(r"(\d+) compiled", summary).group(1))


def test_two_workers_compile_few_programs_twice(tmp_path: Path) -> None:
    """Without a cache each worker compiles every program it meets: the count the summary
    gives is the workers' sum. One process compiled 139 on this corpus; two workers
    taking turns at one queue compiled 220-226 (each met most programs), in ranges of
    similar documents 169-178."""
    one = _compiled(tmp_path / "one", 1)
    two = _compiled(tmp_path / "two", 2)
    assert one <= two <= 1.4 * one, (one, two)
