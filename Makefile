# fxc: `make demo` and `make test` are all a person needs; both run `make setup` first.
#
#   setup      Debian packages (scripts/setup-system.sh, only the missing ones) + .venv/
#              with `pip install -e '.[test]'`, redone only when pyproject.toml or the
#              interpreter changes (the stamp file's name is keyed on both), + the native
#              glslang extension fxc/_glslang*.so (g++, from native/glslang_ext.cpp and
#              Debian's static glslang / SPIRV-Tools; rebuilt when either changes)
#   demo       fxc inspect, compile and preview on the example documents (out/demo/)
#   test       pytest, then ruff
#   lint       ruff only
#   clean      build outputs and caches; distclean also removes .venv/

PYTHON ?= python3
VENV   := .venv
VPY    := $(VENV)/bin/python

# One key for "what the venv was built from": pyproject.toml's content and the interpreter.
PY_ID     := $(shell $(PYTHON) -c 'import sys; print(sys.base_prefix, *sys.version_info[:3])' 2>/dev/null)
SETUP_KEY := $(shell { cat pyproject.toml; echo '$(PY_ID)'; } | sha256sum | cut -c1-16)
STAMP     := $(VENV)/.fxc-setup-$(SETUP_KEY)

export PIP_DISABLE_PIP_VERSION_CHECK := 1

# The in-process glslang (fxc.glslang uses it when it imports, else the CLIs): a CPython
# extension next to the package sources, so the editable install imports it as it is.
# native/build.py says how it is compiled (the wheel's build hook, hatch_build.py, uses it too).
CXX        ?= g++
PY_EXT     := $(shell $(PYTHON) -c 'import sysconfig; print(sysconfig.get_config_var("EXT_SUFFIX"))' 2>/dev/null)
NATIVE     := fxc/_glslang$(PY_EXT)
NATIVE_SRC := native/glslang_ext.cpp native/build.py
# rebuilt when Debian's libraries change too (an upgrade of glslang-dev or spirv-tools)
NATIVE_DEPS := $(wildcard $(foreach l,glslang SPIRV SPIRV-Tools,$(shell $(CXX) -print-file-name=lib$(l).a 2>/dev/null)))

.PHONY: setup system-packages demo test lint clean distclean snapshots golden \
        diagnostic-goldens

setup: $(STAMP) $(NATIVE)

system-packages:
	@scripts/setup-system.sh

$(STAMP): | system-packages
	@test -n '$(PY_ID)' || { echo "make: '$(PYTHON)' does not run; set PYTHON=/path/to/python3 (>= 3.10)" >&2; exit 1; }
	@if [ ! -x $(VPY) ] || [ "$$($(VPY) -c 'import sys; print(sys.base_prefix, *sys.version_info[:3])' 2>/dev/null)" != '$(PY_ID)' ]; then \
	    echo "setup: creating $(VENV) with $(PYTHON) ($(PY_ID))"; \
	    rm -rf $(VENV) && $(PYTHON) -m venv $(VENV); \
	fi
	$(VPY) -m pip install --quiet -e '.[test]'
	@rm -f $(VENV)/.fxc-setup-*
	@touch $@
	@echo "setup: $(VENV) ready"

$(NATIVE): $(NATIVE_SRC) $(NATIVE_DEPS) | system-packages
	@test -n '$(PY_EXT)' || { echo "make: '$(PYTHON)' does not run; set PYTHON=/path/to/python3 (>= 3.10)" >&2; exit 1; }
	CXX='$(CXX)' $(PYTHON) native/build.py $@

demo: setup
	$(VENV)/bin/fxc inspect examples/*.dae
	$(VENV)/bin/fxc compile examples/*.dae -o out/demo
	@echo "demo: shaders and manifest in out/demo/ (see out/demo/manifest.json)"
	@for f in examples/*.dae; do \
	    echo "$(VENV)/bin/fxc preview $$f -o out/demo/contact-sheet-$$(basename $$f .dae).png"; \
	    $(VENV)/bin/fxc preview $$f -o out/demo/contact-sheet-$$(basename $$f .dae).png || exit 1; \
	done
	@echo "demo: contact sheets of the example materials:" out/demo/contact-sheet-*.png

test: setup
	$(VPY) -m pytest
	$(VENV)/bin/ruff check .

# Regenerate the shader snapshots under tests/snapshots/; read `git diff` before committing.
snapshots: setup
	FXC_UPDATE_SNAPSHOTS=1 $(VPY) -m pytest -q tests/test_generate.py tests/test_programmable.py
	@git diff --stat -- tests/snapshots tests/data/programmable || true

# Regenerate the diagnostic goldens (tests/data/diagnostics/*.expected.txt: what fxc compile
# reports for each document there) and docs/diagnostics.md; read `git diff` before committing.
diagnostic-goldens: setup
	FXC_UPDATE_DIAGNOSTICS=1 $(VPY) -m pytest -q tests/test_diagnostic_goldens.py tests/test_diagnostic_catalogue.py
	@git status --short -- tests/data/diagnostics docs/diagnostics.md || true

# Regenerate golden preview images that no longer match; look at them before committing.
golden: setup
	FXC_UPDATE_GOLDEN=1 $(VPY) -m pytest -q tests/test_render_golden.py
	@git status --short -- golden_images || true

lint: setup
	$(VENV)/bin/ruff check .

clean:
	rm -rf build dist out tests/_output .pytest_cache .ruff_cache *.egg-info
	rm -f fxc/_glslang*.so fxc/_glslang*.so.tmp
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
