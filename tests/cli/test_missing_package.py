"""A Python package a command needs that is not installed: exit status 2 and what to install."""

from __future__ import annotations

import sys
from typing import Any

import pytest

from fvvgraph.cli import main


@pytest.mark.parametrize(("package", "install"),
                         [("imageio_ffmpeg", "imageio-ffmpeg"), ("pxr", "usd-core"),
                          ("av", "av"), ("distributed", "fvvgraph[scale]")])
def test_a_missing_package_is_a_clear_exit_2(package: str, install: str,
                                              monkeypatch: pytest.MonkeyPatch,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    import fvvgraph.cli.budget as budget

    def needs_it(args: Any) -> int:
        __import__(package)
        return 0

    monkeypatch.setitem(sys.modules, package, None)  # import raises ModuleNotFoundError
    monkeypatch.setattr(budget, "run", needs_it)
    assert main(["budget", "graph.json"]) == 2
    err = capsys.readouterr().err
    assert f"needs the Python package '{package}'" in err and f"pip install '{install}'" in err
    assert "internal error" not in err


def test_a_missing_module_of_fvvgraph_s_own_stays_an_internal_error(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import fvvgraph.cli.budget as budget

    def broken(args: Any) -> int:
        raise ModuleNotFoundError("No module named 'fvvgraph.nowhere'", name="fvvgraph.nowhere")

    monkeypatch.setattr(budget, "run", broken)
    assert main(["budget", "graph.json"]) == 1
    assert "internal error" in capsys.readouterr().err
