# make demo : create .venv, install brdfviz into it, write the demo into out/
# make test : the same set-up with the test extras, then run the test suite
#
# Stamp files in .venv record what has been installed, so repeated runs do not reinstall;
# editing pyproject.toml triggers a reinstall. `make clean` removes .venv and out/.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out

# Debian packages for offscreen OpenGL (VTK through pyvista: EGL, with OSMesa as the fallback)
# and, for the tests, a virtual X display for the interactive lobe window, a headless
# browser for `brdfviz explore` (Playwright drives Debian's chromium; it downloads none) and
# LLVM 19 for Mitsuba 3, the tests' peer: its Dr.Jit (1.5) JIT-compiles through the newest
# libLLVM it finds in the system, and with Debian 12's LLVM 15 (what Mesa brings) its float32
# kernels fail to compile ("LLVM ERROR: Cannot select: ... fmaximum"), killing the process.
GL_PACKAGES   := libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6
TEST_PACKAGES := xvfb xauth chromium libllvm19

.PHONY: demo test venv clean

demo: $(VENV)/.installed
	$(BIN)/brdfviz demo --out $(OUT)/

# The suite runs in one pytest-xdist session, one worker per core (TEST_JOBS=0: in
# pytest's own process).
# Each test file stays on one worker (--dist loadfile), so a file's module fixtures are built
# once, and the files start in the order of the collection (--no-loadscope-reorder), where
# tests/conftest.py puts the longest first, the demo's test before them all: the demo runs its
# parts in one process per core, which on a first run compile the numba kernels the demo needs
# into numba's shared cache while the other worker runs the next files (those that compile
# kernels only tests use come first), so no core waits for the demo and the files that follow
# load the demo's kernels from the cache; the longest-first order lets both workers finish at
# about the same time.
TEST_JOBS ?= auto

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadfile --no-loadscope-reorder

venv: $(VENV)/.created

# On a fresh Debian/Ubuntu machine `python3 -m venv` fails until python3-venv (ensurepip)
# is installed; install it then (as root) and try again.
$(VENV)/.created:
	$(PYTHON) -m venv $(VENV) || { \
	  echo "make: python3 -m venv failed; installing python3-venv with apt-get" >&2; \
	  rm -rf $(VENV); \
	  apt-get update && apt-get install -y python3-venv && $(PYTHON) -m venv $(VENV); }
	touch $@

# The venv's own pip and setuptools are the ones its Python bundles (pip 23 for 3.11); a current
# pip resolves the ~100 packages of the test extras faster (on this machine 19 s against 24 s of
# the install's 37 s), and a current setuptools (the build-system's >= 68) lets pip build our
# editable wheel in the venv (--no-build-isolation) instead of installing setuptools into a
# throw-away build environment first (2-4 s); from 70.1 on it needs no `wheel` package for that.
# The installs below take this as an order-only prerequisite: a venv made before it gets it
# once, without reinstalling everything.
$(VENV)/.tools: $(VENV)/.created
	$(BIN)/python -m pip install -q --no-compile --upgrade pip 'setuptools>=70.1'
	touch $@

# Install the Debian packages in $(1) that are missing (as root, with apt-get); on a system
# without dpkg, say what is needed and go on.
define apt_install
	@command -v dpkg >/dev/null || { echo "make: no dpkg; make sure these are installed: $(1)" >&2; exit 0; }; \
	missing=$$(for p in $(1); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "make: installing Debian packages:" $$missing >&2; \
	  if [ "$$(id -u)" != 0 ]; then \
	    echo "make: not root; run: apt-get install -y" $$missing >&2; exit 1; fi; \
	  apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $$missing; \
	fi
endef

$(VENV)/.system: $(VENV)/.created
	$(call apt_install,$(GL_PACKAGES))
	touch $@

$(VENV)/.system-test: $(VENV)/.system
	$(call apt_install,$(TEST_PACKAGES))
	touch $@

# pip compiles every module it installs to bytecode, one file after another (about 40 of the
# 70 s of installing the test extras here). Instead: install without compiling, then compile
# in one process per core (compileall -j 0), leaving out the packages' own test suites, which
# nothing imports. The bytecode is written now because Python may be told not to write it when
# it imports (PYTHONDONTWRITEBYTECODE), and then every process would compile from source.
# Nor pip's and setuptools' own modules: only pip imports them, once per install. Our own
# packages are compiled too: the demo, the Dask workers and the commands the tests run in a
# process of their own import them, each compiling them again from source without it.
# A file that does not compile (pip skips those silently) is no reason to stop: say so, go on.
PIP_INSTALL := $(BIN)/python -m pip install --no-compile --no-build-isolation
COMPILE     := $(BIN)/python -m compileall -q -j 0 \
               -x '/site-packages/(.+/tests?/|(pip|setuptools|pkg_resources|_distutils_hack)/)' \
               "$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_path("purelib"))')" brdfviz cli \
               >/dev/null || echo "make: some installed modules did not compile to bytecode" >&2

$(VENV)/.installed: $(VENV)/.system pyproject.toml | $(VENV)/.tools
	$(PIP_INSTALL) -e .
	$(COMPILE)
	touch $@

$(VENV)/.installed-test: $(VENV)/.system-test pyproject.toml | $(VENV)/.tools
	$(PIP_INSTALL) -e '.[test]'
	$(COMPILE)
	touch $@ $(VENV)/.installed

clean:
	rm -rf $(VENV) $(OUT)
