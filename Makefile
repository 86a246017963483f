# Set-up and checks on a fresh Debian machine with Python 3.11: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= out

.PHONY: run test install lint typecheck pytest clean browser nc-interpreter

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

# An editable install of the checkout: powerhead/robot is a symbolic link to robot/ (and so on
# for each subpackage folder), so Python and mypy read the files where they are.
install: $(BIN)/python
	$(BIN)/python -m pip install -q "setuptools>=68" wheel
	$(BIN)/python -m pip install -q --no-build-isolation -e '.[dev]'

run: install
	$(BIN)/powerhead report --out $(OUT)/report

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: install
	$(BIN)/mypy powerhead

# The browser test renders the viewer in Debian's Chromium: install it when it is missing.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
browser:
	@if [ ! -x /usr/bin/chromium ]; then \
		echo "installing Debian's chromium for the browser test"; \
		$(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq chromium; \
	fi

# The NC-program check reads G-code with LinuxCNC's own interpreter, rs274, from Debian's
# linuxcnc-uspace (without its recommends: the interpreter and its libraries, no GUI); the
# LinuxCNC kinematics component is built with halcompile against kinematics.h from
# linuxcnc-uspace-dev and loaded with halrun.
nc-interpreter:
	@if ! command -v rs274 >/dev/null 2>&1 || ! command -v halcompile >/dev/null 2>&1; then \
		echo "installing Debian's linuxcnc-uspace and linuxcnc-uspace-dev (rs274, halcompile, halrun)"; \
		$(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends linuxcnc-uspace linuxcnc-uspace-dev; \
	fi

# Both cores (pytest-xdist): one test file per worker at a time, so a file's fixtures are built
# once. Side by side runs of rs274 and of the LinuxCNC machine each have a HOME of their own
# (LinuxCNC maps its tool table to $HOME/.tool.mmap).
pytest: install browser nc-interpreter
	$(BIN)/python -m pytest -n 2 --dist loadfile

test: lint typecheck pytest

clean:
	rm -rf build *.egg-info .mypy_cache .pytest_cache .ruff_cache
