"""fxc's fuzzing kit (issue 11): a structure-aware mutator, the properties every input must
keep, a sandbox that watches what fxc opens, and a delta-debugging minimiser.

Imported by the tests (`tests/test_fuzz.py`: bounded, deterministic campaigns) and by
`bench/fuzz.py` (long campaigns: atheris for N seconds, then M CLI mutants). The atheris
target itself is `tests/fuzzing/atheris_target.py`, run in a subprocess.

- `mutator.mutate(data, rng)`: lxml-based mutations of a COLLADA document (elements
  deleted, duplicated, swapped; references retargeted; numbers made odd; hostile snippets
  injected), seeded, so a (seed document, seed) pair names a mutant for ever.
- `harness`: `Sandbox` (a temp asset root holding the input, a sentinel file outside it,
  an output folder next to it), an audit hook on `open`/`os.*` events, `check_in_process`
  (load → read → resolve → generate/programmable analysis, no output written) and
  `check_cli` (`fxc.cli.main` in process, output captured, root snapshotted).
- `minimise.minimise(data, still_fails)`: remove subtrees while the input still fails the
  same way.
"""
