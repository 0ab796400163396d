"""The one way a reproduction writes its report (`Report`): ``results.json``, then ``figures/`` and ``report.md``,
the text a Markdown template of its own (``steerable/data/reports/NAME.md``) filled with its numbers and tables
(`render`, `table`); the words the reports share are read from the same folder (`labels`, `phrases`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from steerable.files import write_json_atomic, write_text_atomic
from steerable.words import render


def write_report(out_dir: str | Path, data: Any, markdown: Callable[[Path], str], *, name: str = "report.md") -> Path:
    """Write ``data`` as ``results.json`` into ``out_dir``, then ``markdown(figures)`` (which draws into
    ``figures/`` what its text shows) as the report; returns the report's path."""
    out_dir = Path(out_dir)
    write_json_atomic(out_dir / "results.json", data, indent=None)
    return write_text_atomic(out_dir / name, markdown(out_dir / "figures"))


@dataclass(frozen=True)
class Report:
    """How one experiment's results become its report: the template ``data/reports/TEMPLATE.md``; ``fill``,
    which draws the figures into the folder it is given and returns the template's values; and ``kept``, what
    of the results ``results.json`` keeps (all of them unless it says otherwise)."""

    template: str
    fill: Callable[..., Mapping[str, Any]]
    kept: Callable[[dict[str, Any]], Any] = lambda results: results

    def write(self, results: dict[str, Any], out_dir: str | Path, *, command: str, **context: Any) -> Path:
        """``results.json``, ``figures/`` and the report in ``out_dir`` (`write_report`); ``fill`` is given the
        results, the figures' folder, ``out_dir`` and ``context``. Returns the report's path."""
        out = Path(out_dir)

        def markdown(figures: Path) -> str:
            return render(self.template, results, command=command, **self.fill(results, figures, out=out, **context))

        return write_report(out, self.kept(results), markdown)
