"""`fxc lint`: every diagnostic of load → resolve → compile, reported for CI, writing nothing.

The pipeline is the one `fxc compile` runs (`fxc.pipeline`, `fxc.compile` in check-only
mode); this package only adds what a linter needs on top: a column where one is known,
stable fingerprints, inline suppressions, code selection, baselines, XSD validation and
report formats (text, JSON, GitHub annotations, SARIF 2.1.0, JUnit XML).

Modules: run (the run), finding, sources, suppress, baseline, schema, formats
(text/json/github), sarif, junit, cli (the subcommand). Nothing is imported here, so that
`fxc --help` does not load the compiler.
"""

#: The report formats (`--format`, `LintResult.render`): here, where the CLI's parser and
#: the formats both take them without importing the compiler.
FORMATS = ("text", "json", "github", "sarif", "junit")
