"""The auvblocks command: dispatch, reproduce's files, errors."""

import importlib
import json

import pytest

from auvblocks import cli


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in ("reproduce", "margins", "sweep"):
        assert name in out


def test_unknown_command_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["fly"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_reproduce_bad_reading_is_an_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["reproduce", "--reading", "filter_only"])
    assert exc.value.code == 2
    assert "filter_only" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_writes_metrics_and_figures(tmp_path, capsys):
    """The main job, as the README runs it (one reading, to keep the test short)."""
    assert cli.main(["reproduce", "--out", str(tmp_path), "--reading", "filter_then_saturate"]) == 0
    out = capsys.readouterr().out
    assert "Table 3" in out and "Table 4" in out and "analysis/proposed_pitch.md" in out
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["actuator_model"] == "filter_then_saturate"
    assert len(data["scenarios"]) == 5
    for n in range(6, 12):
        assert (tmp_path / f"fig{n}.png").stat().st_size > 10_000
    for run in data["runs"]["filter_then_saturate"].values():
        assert run["rhs_evaluations"] > 0 and run["wall_time_s"] > 0


def test_version_prints_the_package_version(capsys):
    import auvblocks

    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"auvblocks {auvblocks.__version__}"


@pytest.mark.parametrize("argv", [["--help"], ["reproduce", "--help"], ["margins", "--help"]])
def test_help_is_plain_text_with_examples(argv, capsys):
    with pytest.raises(SystemExit):
        cli.main(argv)
    out = capsys.readouterr().out
    for markup in ("``", ":func:", ":class:", ":mod:"):
        assert markup not in out
    if argv == ["--help"]:
        for name in importlib.import_module("auvblocks.cli.command").COMMANDS:
            assert f"auvblocks {name} " in out.split("examples:")[1]
    else:
        assert f"auvblocks {argv[0]} " in out.split("example:")[1]
