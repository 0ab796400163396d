# The few commands people type. The README's two set-up commands create .venv.
PY := .venv/bin/python

.PHONY: test lint typecheck format readme report benchmarks figures check

test:
	$(PY) -m pytest -q

lint:
	.venv/bin/ruff check src tests scripts
	.venv/bin/ruff format --check src tests scripts

format:
	.venv/bin/ruff format src tests scripts
	.venv/bin/ruff check --fix src tests scripts

typecheck:
	.venv/bin/mypy

# Regenerate the results block of README.md and the scenario pictures from the code.
readme:
	$(PY) scripts/update_readme.py

# Re-render results/{grid,keydoor,walls}/report.md and their figures from their results.json (no training).
report:
	$(PY) scripts/render_report.py grid
	$(PY) scripts/render_report.py keydoor
	$(PY) scripts/render_report.py keydoor results/keydoor-rnd-only --config configs/keydoor-rnd-only.json
	$(PY) scripts/render_report.py walls

# Rewrite BENCHMARKS.md from results/bench/bench.json (the output of `steerable bench --out DIR`).
benchmarks:
	$(PY) scripts/update_benchmarks.py

figures:
	for s in grid-26 grid-20 four-rooms keydoor; do .venv/bin/steerable scenarios draw $$s --png docs/scenarios/$$s.png --oracle; done
	$(PY) -c "from steerable.envs.keydoor import default_stages; from steerable.experiments.figures import draw_keydoor_stages; draw_keydoor_stages(default_stages(), 'docs/keydoor.png')"

check: lint typecheck test
