# cw1 — one entry point for setup, demo, tests and benchmarks on Debian 12 and 13.
#   make setup   install what is missing (apt, venv), build the catkin workspace
#   make demo    the main job: the youBot demo, headless, on the bundled bag
#   make test    setup, then every pytest and rostest test (non-zero on any failure)
#   make test-noetic  the ROS-free tests on Noetic's Python 3.8, numpy 1.17, scipy 1.3 (PY38=...)
#   make bench   the benchmarks (figures, no pass/fail)
#   make docs    the generated tables and pictures of docs/, from bench/ and demo/
SHELL := /bin/bash
.DEFAULT_GOAL := help

ROOT    := $(CURDIR)
SYS_PY  := /usr/bin/python3
VENV    := $(ROOT)/.venv
WS      ?= $(ROOT)/build/catkin_ws
SUDO    := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
# Debian's ROS 1 and the tools around it: one list, with what each package is for.
APT_PKGS := $(shell sed 's/\#.*//' $(ROOT)/debian-packages.txt | awk 'NF { print $$1 }')
# catkin and every node must see Debian's Python, whatever pyenv puts on PATH.
CLEAN_PATH := /usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin

.PHONY: help setup apt venv build demo test test-noetic pytest rostest bench docs clean

help:
	@sed -n '2,7p' Makefile | sed 's/^# *//'

setup: apt venv build

apt:
	@missing=$$(for p in $(APT_PKGS); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "apt: installing" $$missing; \
	  $(SUDO) apt-get update -qq && \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null \
	  || { echo "apt: installing failed"; exit 1; }; \
	else echo "apt: all $(words $(APT_PKGS)) packages present"; fi
	@env -u PYTHONPATH PATH=$(CLEAN_PATH) $(SYS_PY) scripts/check_deps.py

venv: $(VENV)/.requirements.stamp

$(VENV)/.requirements.stamp: requirements.txt
	@[ -x $(VENV)/bin/python ] || $(SYS_PY) -m venv --system-site-packages $(VENV)
	@$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt 2>&1 \
	  | grep -v 'is ignored: it is neither' || true
	@$(VENV)/bin/python -c 'import xacro, urdf_parser_py, mpmath, pytest, hypothesis, vermin, copydetect, rospy, numpy'
	@touch $@
	@echo "venv: $(VENV) ready"

build: apt venv
	@# The package in the workspace is a folder of links to the repository's
	@# entries, all but build/: a link to the whole repository would hold the
	@# workspace inside itself, a loop that rosrun's search trips over.
	@if [ -L $(WS)/src/cw1 ]; then rm $(WS)/src/cw1; fi
	@mkdir -p $(WS)/src/cw1
	@for entry in $$(ls -A $(ROOT)); do \
	  case $$entry in build|.git) ;; *) ln -sfn $(ROOT)/$$entry $(WS)/src/cw1/$$entry ;; esac; \
	done
	@find $(WS)/src/cw1 -maxdepth 1 -xtype l -delete
	@cd $(WS) && env -u PYTHONPATH PATH=$(CLEAN_PATH) catkin_make \
	  -DPYTHON_EXECUTABLE=$(SYS_PY) -DCATKIN_ENABLE_TESTING=ON > $(WS)/build.log 2>&1 \
	  || { tail -n 40 $(WS)/build.log; echo "catkin_make failed, see $(WS)/build.log"; exit 1; }
	@echo "build: catkin workspace $(WS) ready (source env.sh)"

demo: setup
	@. ./env.sh && python scripts/demo.py

test: setup
	@status=0; \
	$(MAKE) --no-print-directory pytest || status=1; \
	$(MAKE) --no-print-directory rostest || status=1; \
	exit $$status

# The ROS-free tests (pytest --ros-free, see test/unit/conftest.py) on Ubuntu 20.04's Python
# modules (requirements-noetic.txt) in a venv of a Python 3.8: PY38=/path/to/python3.8, else
# pyenv's newest 3.8 (in PYENV_ROOT, ~/.pyenv or the user's home from passwd, should HOME be
# unset), else python3.8 on PATH. Without one it says so and exits 0, running nothing.
NOETIC_VENV := $(ROOT)/build/noetic-venv
PY38 ?=

test-noetic:
	@py="$(PY38)"; \
	if [ -z "$$py" ]; then \
	  home=$$(getent passwd "$$(id -un)" | cut -d: -f6); \
	  py=$$(ls -d $${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.8.*/bin/python3.8 $$home/.pyenv/versions/3.8.*/bin/python3.8 \
	    2>/dev/null | sort -uV | tail -n 1); \
	  [ -n "$$py" ] || py=$$(command -v python3.8 || true); \
	  if [ -z "$$py" ] || ! "$$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 8))' 2>/dev/null; then \
	    echo "test-noetic: no Python 3.8 here (none in pyenv, none on PATH): the ROS-free tests were NOT run on"; \
	    echo "test-noetic: Noetic's Python; name one with: make test-noetic PY38=/path/to/python3.8"; \
	    exit 0; \
	  fi; \
	elif ! "$$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 8))'; then \
	  echo "test-noetic: PY38=$$py is not a Python 3.8"; exit 1; \
	fi; \
	want="$$("$$py" -c 'import sys; print(sys.executable)') $$(sha256sum < requirements-noetic.txt | cut -c1-16)"; \
	if [ "$$(cat $(NOETIC_VENV)/.requirements.stamp 2>/dev/null)" != "$$want" ]; then \
	  echo "test-noetic: making $(NOETIC_VENV) from $$py with requirements-noetic.txt"; \
	  rm -rf $(NOETIC_VENV) && "$$py" -m venv $(NOETIC_VENV) && \
	  env -u PYTHONPATH $(NOETIC_VENV)/bin/python -m pip install --disable-pip-version-check \
	    -r requirements-noetic.txt > $(NOETIC_VENV)/pip.log 2>&1 \
	  || { tail -n 30 $(NOETIC_VENV)/pip.log; echo "test-noetic: pip failed, see $(NOETIC_VENV)/pip.log"; exit 1; }; \
	  echo "$$want" > $(NOETIC_VENV)/.requirements.stamp; \
	fi; \
	echo "== pytest --ros-free: test/unit on $$(env -u PYTHONPATH $(NOETIC_VENV)/bin/python -c \
	  'import sys, numpy, scipy; print("Python", sys.version.split()[0], "numpy", numpy.__version__, "scipy", scipy.__version__)')"; \
	env -u PYTHONPATH PATH=$(NOETIC_VENV)/bin:$$PATH $(NOETIC_VENV)/bin/python -m pytest --ros-free -p no:cacheprovider

pytest:
	@echo "== pytest: test/unit"
	@. ./env.sh && python -m pytest

rostest:
	@echo "== rostest: test/ros (catkin_make run_tests)"
	@rm -rf $(WS)/build/test_results
	@. ./env.sh && cd $(WS) && catkin_make run_tests -j1 > $(WS)/rostest.log 2>&1; \
	  rc=$$?; grep -E '^(\[ROSTEST\]|\[Testcase|SUMMARY|  \* RESULT|  \* TESTS|  \* ERRORS|  \* FAILURES|-- run_tests)' $(WS)/rostest.log || true; \
	  [ $$rc = 0 ] || tail -n 60 $(WS)/rostest.log
	@. ./env.sh && catkin_test_results $(WS)/build/test_results/cw1 >/dev/null; rc=$$?; \
	  python scripts/test_summary.py $(WS)/build/test_results/cw1 && exit $$rc

bench: setup
	@. ./env.sh && for b in scripts/bench/bench_*.py; do python $$b || exit 1; done

# The benchmark tables of docs/performance.md from bench/*.json, the pictures of docs/ from demo/.
docs:
	@$(SYS_PY) scripts/make_docs.py

clean:
	rm -rf $(WS) demo bench
