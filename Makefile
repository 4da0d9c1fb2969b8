# The two commands of the README: `make demo` runs the main job, `make test` the tests.
# Both install what is missing first (scripts/setup.sh) and skip what is up to date.
SHELL := /bin/bash
RUN := source scripts/env.sh &&

.PHONY: demo test setup clean bench

setup:
	@scripts/setup.sh

demo: setup
	@$(RUN) simxr demo

test: setup
	@$(RUN) python -m pytest

bench: setup
	@$(RUN) for b in bench/bench_*.py; do python "$$b"; done

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log ros_ws/.simxr-built
