# The few commands people type. The README's two set-up commands create .venv.
PY := .venv/bin/python

.PHONY: test lint typecheck format readme report benchmarks figures screenshot check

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

# Regenerate the generated blocks of README.md and docs/*.md from the code and the committed results.
readme:
	$(PY) scripts/update_readme.py

# Re-render results/{grid,keydoor,walls,unseen}/report.md and their figures from their results.json (no training).
report:
	$(PY) scripts/render_report.py grid
	$(PY) scripts/render_report.py keydoor
	$(PY) scripts/render_report.py keydoor results/keydoor-rnd-only --config keydoor-rnd-only
	$(PY) scripts/render_report.py walls
	$(PY) scripts/render_report.py unseen

# Rewrite BENCHMARKS.md from results/bench/bench.json (the output of `steerable bench --out DIR`).
benchmarks:
	$(PY) scripts/update_benchmarks.py

# Redraw every picture under docs/ and record what each was drawn from (docs/figures.json; a test checks it).
figures:
	$(PY) scripts/figures.py

# The web page's picture in the README: the end-to-end test's screenshot (needs Debian's chromium).
screenshot:
	STEERABLE_SCREENSHOT=docs/web.png $(PY) -m pytest -q tests/web/test_page.py
	$(PY) scripts/figures.py --record docs/web.png

check: lint typecheck test
