# LearningFlow Studio: `make run` starts the dashboard with a demo run; `make test` runs every test.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
BUNDLE := frontend/static/build/review.js

.PHONY: run test lint lock assets system-deps clean help

help:
	@echo "make run    - set up, then start the web server + a Celery worker with a demo run (embedded SQLite)"
	@echo "make test   - set up, then run ruff and the whole test suite (browser tests included)"
	@echo "make lock   - re-pin constraints.txt to the versions the venv holds (after changing dependencies)"

# Every dependency at the exact version of constraints.txt: a fresh clone trains with the numerics it was measured with.
$(STAMP): pyproject.toml constraints.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test]'
	touch $@

# Re-pin constraints.txt to what the venv holds now (after changing pyproject.toml's dependencies).
lock: $(STAMP)
	{ sed -n '1,2p' constraints.txt; $(PY) -m pip freeze --exclude-editable | grep -v -i -E '^(torch|pip|setuptools|wheel)=='; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

$(BUNDLE): frontend/package.json frontend/package-lock.json frontend/build.mjs $(wildcard frontend/js/*.js)
	cd frontend && npm ci --no-audit --no-fund --loglevel=error && npm run --silent build

assets: $(BUNDLE)

# Debian packages the tests need: Chromium for the browser tests, docker-compose to validate the compose file,
# libseccomp2 for the reward sandbox's seccomp filter.
system-deps:
	@if ! command -v chromium >/dev/null || ! command -v docker-compose >/dev/null || ! ldconfig -p | grep -q libseccomp.so.2; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium docker-compose libseccomp2 >/dev/null; \
	fi

run: $(STAMP) assets
	$(VENV)/bin/learningflow run

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test: $(STAMP) assets system-deps lint
	$(PY) -m pytest -q --numprocesses=auto --maxprocesses=4 --dist loadscope

clean:
	rm -rf $(VENV) frontend/node_modules frontend/static/build .var
