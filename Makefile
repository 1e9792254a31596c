# auvpolar: derivations -> generated/ -> runtime. `make run` and `make test` are the entry points.
PY := .venv/bin/python
export PYTHONHASHSEED := 0
# The stamp records what was installed from: a changed pyproject.toml reinstalls.
STAMP := .venv/.installed

.PHONY: install derive verify verify-yang verify-bluerov2 lint test test-slow test-all run bench bench-quick fuzz certify clean campaign

install: $(STAMP)

$(STAMP): pyproject.toml
	python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[derive,plot,dev,certify,control,pandas,fmu,campaign,tune,logs,notebook,report]'
	touch $(STAMP)

# the two specs derive side by side (2 cores: make derive stays near the time of the larger one)
derive: $(STAMP)
	$(PY) -m derivations.derive --spec specs/bluerov2.py --out generated/bluerov2 & other=$$!; \
	$(PY) -m derivations.derive --spec specs/yang.py --out generated; status=$$?; \
	wait $$other || status=1; exit $$status

# each generated folder against the spec it must come from (not the one its spec.json records); the
# two folders side by side as in make derive (2 cores: about the time of one), each one's output kept
# together (-Otarget)
verify: $(STAMP)
	$(MAKE) --no-print-directory -j2 -Otarget verify-yang verify-bluerov2

verify-yang: $(STAMP)
	$(PY) -m derivations.freshness generated --spec specs/yang.py
	$(PY) -m auvpolar verify

verify-bluerov2: $(STAMP)
	$(PY) -m derivations.freshness generated/bluerov2 --spec specs/bluerov2.py
	$(PY) -m auvpolar verify --generated generated/bluerov2

# one pytest-xdist worker per core (docs/testing.md: the apt packages it needs, its time); loadfile
# keeps a file's tests on one worker, so a module's C builds are made once
PYTEST := $(PY) -m pytest -q -n auto --dist loadfile
# ruff over the tree, mypy over the public APIs (pyproject.toml's [tool.ruff] and [tool.mypy] state the
# rules and the files; docs/testing.md): a few seconds, so `make test` runs it first and fails on a finding
lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m mypy

# every test but the slow ones (tests/slow_tests.py), after lint: within 6 minutes on 2 cores
test: lint
	$(PYTEST) -m "not slow"

# the slow ones: sanitizers, fuzzers, cross compilers, whole derivations, clusters, z3, the browser (about 36 minutes)
test-slow: $(STAMP)
	$(PYTEST) -m slow

# both in one run, after lint
test-all: lint
	$(PYTEST)

# the k4 sweep: below k4 = k1 m_v the paper's law still arrives, with phi stalled; REPORT.md includes it
run: verify
	$(PY) -m auvpolar sweep --law paper --vary k4=1.0:3.0:21 --out out --no-progress
	$(PY) -m auvpolar simulate --law paper,corrected,cartesian --out out

bench: $(STAMP)
	$(PY) -m bench.run

bench-quick: $(STAMP)
	$(PY) -m bench.run --quick

# libFuzzer over the C API, both builds, FUZZ_SECONDS each (tests/fuzz/Makefile); keeps tests/fuzz/corpus/
fuzz:
	$(MAKE) -C tests/fuzz run

# z3 certificates (docs/certificates.md): out/certificates.json, out/CERTIFICATES.md, out/certified_set.png
certify: $(STAMP)
	$(PY) -m derivations.certify --spec specs/yang.py --scenario scenarios/campaign-section4.toml --out out
	$(PY) -m auvpolar.certified --out out
	$(PY) -m derivations.certify --spec specs/bluerov2.py --scenario scenarios/bluerov2-heavy.toml --out out/bluerov2
	$(PY) -m auvpolar.certified --generated generated/bluerov2 --out out/bluerov2

# the shipped campaigns, small: three laws x conditions (a)-(f) on Section 4's vehicle, then the BlueROV2
# Heavy (generated/bluerov2, from specs/bluerov2.py) with a 0.2 m/s current, noise and 10 Hz control set
# on its scenario, and on the same draws the laws of examples/bluerov2_current.py and the PID at their tuned
# gains (each law its own tuned scenario, examples/bluerov2_*.toml) (the observers and the tuned PID again on 1,000 starts: the acceptance draws), and Section 4's
# tuned PID beside its laws; out/campaign/*/CAMPAIGN.md. --resume: a re-run continues, or only redraws the report.
CAMPAIGN_RUN := $(PY) -m auvpolar campaign --mismatch 0.2 --seed 1 --resume --no-progress
CAMPAIGN := $(CAMPAIGN_RUN) --law paper,corrected,cartesian
BLUEROV2_TRUTH := --set current_x=0.2 --set sigma_x=0.01 --set sigma_y=0.01 --set sigma_psi=0.01 \
	--set sigma_u=0.01 --set sigma_v=0.01 --set sigma_r=0.01 --set f_c=10 --set e_stop=0.05 --set t_final=60 \
	--set hold_time=10
BLUEROV2_VARY := --vary 'e0=log:0.3:10' --vary 'theta0=uniform:-pi:pi'
BLUEROV2_DRAWS := --samples 100 $(BLUEROV2_VARY)
# the acceptance draws of the real-vehicle laws: 1,000 starts over the same ranges (seed 1)
BLUEROV2_ACCEPTANCE_DRAWS := --samples 1000 $(BLUEROV2_VARY)
SECTION4_DRAWS := --samples 600 --vary 'e0=log:0.1:100' --vary 'theta0=uniform:-pi:pi'
campaign: verify build/bluerov2_current/spec.json build/pid_bluerov2/spec.json build/yang_current/spec.json \
		build/pid/spec.json
	$(CAMPAIGN) --scenario scenarios/campaign-section4.toml $(SECTION4_DRAWS) --out out/campaign/section4
	if [ -f generated/bluerov2/spec.json ]; then \
		$(CAMPAIGN) --generated generated/bluerov2 --scenario scenarios/bluerov2-heavy.toml $(BLUEROV2_TRUTH) \
			$(BLUEROV2_DRAWS) --out out/campaign/bluerov2; \
	else echo "campaign: no generated/bluerov2 (make derive writes it): the BlueROV2 Heavy campaign skipped"; fi
	$(CAMPAIGN_RUN) --generated build/bluerov2_current --scenario examples/bluerov2_current_observer.toml \
		--law current_observer $(BLUEROV2_TRUTH) $(BLUEROV2_DRAWS) --out out/campaign/bluerov2_current
	$(CAMPAIGN_RUN) --generated build/bluerov2_current --scenario examples/bluerov2_los_observer.toml \
		--law los_observer $(BLUEROV2_TRUTH) $(BLUEROV2_DRAWS) --out out/campaign/bluerov2_los_observer
	$(CAMPAIGN_RUN) --generated build/bluerov2_current --scenario examples/bluerov2_linear_integral.toml \
		--law linear_integral $(BLUEROV2_TRUTH) $(BLUEROV2_DRAWS) --out out/campaign/bluerov2_linear_integral
	$(CAMPAIGN_RUN) --generated build/pid_bluerov2 --scenario examples/pid_bluerov2_tuned.toml --law pid \
		$(BLUEROV2_TRUTH) $(BLUEROV2_DRAWS) --out out/campaign/bluerov2_pid_tuned
	$(CAMPAIGN_RUN) --generated build/bluerov2_current --scenario examples/bluerov2_current_observer.toml \
		--law current_observer $(BLUEROV2_TRUTH) $(BLUEROV2_ACCEPTANCE_DRAWS) --out out/campaign/bluerov2_current_1000
	$(CAMPAIGN_RUN) --generated build/bluerov2_current --scenario examples/bluerov2_los_observer.toml \
		--law los_observer $(BLUEROV2_TRUTH) $(BLUEROV2_ACCEPTANCE_DRAWS) --out out/campaign/bluerov2_los_observer_1000
	$(CAMPAIGN_RUN) --generated build/pid_bluerov2 --scenario examples/pid_bluerov2_tuned.toml --law pid \
		$(BLUEROV2_TRUTH) $(BLUEROV2_ACCEPTANCE_DRAWS) --out out/campaign/bluerov2_pid_tuned_1000
	$(CAMPAIGN_RUN) --generated build/yang_current --scenario examples/yang_current_observer.toml \
		--law current_observer,bounded_observer $(SECTION4_DRAWS) --out out/campaign/section4_current
	$(CAMPAIGN_RUN) --generated build/pid --scenario examples/pid_section4_tuned.toml --law pid \
		$(SECTION4_DRAWS) --out out/campaign/section4_pid_tuned

# the BlueROV2 laws of examples/ (their tuned gains: examples/*.toml), derived into build/ for make campaign;
# re-derived when the pipeline, the specs or an example they import changes (yang_current.py takes its
# laws from bluerov2_current.py, and the truth plant's C from derivations/c)
DERIVE_SOURCES := $(shell find derivations specs examples -name '*.py' -o -name '*.c' -o -name '*.j2')
build/%/spec.json: examples/%.py $(DERIVE_SOURCES) $(STAMP)
	$(PY) -m derivations.derive --spec $< --out build/$*

clean:
	rm -rf out build .pytest_cache
