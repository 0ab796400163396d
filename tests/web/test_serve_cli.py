"""`steerable serve`'s refusals: one line and exit 2, before any server starts."""

import importlib.util

from steerable.cli import main


def _refused(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err
    return err


def test_serve_without_the_web_extra_names_it(capsys, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "fastapi" else real(name, *a))
    err = _refused(capsys, ["serve", str(tmp_path)])
    assert "'.[web]'" in err and "fastapi" in err


def test_serve_refuses_what_holds_no_run(capsys, tmp_path):
    assert "no such run directory" in _refused(capsys, ["serve", str(tmp_path / "missing")])
    assert "holds no run" in _refused(capsys, ["serve", str(tmp_path)])
    assert "--port must be at most 65535" in _refused(capsys, ["serve", str(tmp_path), "--port", "70000"])
