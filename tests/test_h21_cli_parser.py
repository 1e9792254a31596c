"""The command line's own machinery: --version, no prefix matching, "did you mean", one error format
(`auvpolar CMD: error: ...` after CMD's usage, exit 2), and a top-level --help that lists every command."""
import re
import tomllib
from pathlib import Path

import pytest

from auvpolar import cli

ROOT = Path(__file__).resolve().parents[1]
# written here, not read from cli.COMMANDS: the help must list what a user can type
COMMAND_NAMES = ["derive", "verify", "simulate", "sweep", "keys", "export-fmu", "campaign", "tune"]


def fail(argv, capsys):
    """Run the CLI expecting an argparse refusal: (exit code, stderr lines)."""
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    return info.value.code, capsys.readouterr().err.strip().splitlines()


def test_version_is_the_pyproject_version(capsys):
    import auvpolar
    expected = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"auvpolar {expected}"
    assert auvpolar.__version__ == expected


def test_prefix_of_an_option_is_refused_with_the_option_it_is_near(tmp_path, capsys):
    code, err = fail(["simulate", "--la", "paper", "--t-final", "0.01", "--no-plots", "--out", tmp_path / "o"], capsys)
    assert code == 2 and not (tmp_path / "o").exists()
    assert err[0].startswith("usage: auvpolar simulate ")
    assert err[-1].startswith("auvpolar simulate: error: unrecognized arguments: --la")
    assert "did you mean --law?" in err[-1]


def test_mistyped_command_gets_the_nearest(capsys):
    code, err = fail(["simulat", "--law", "paper"], capsys)
    assert code == 2 and err[-1].startswith("auvpolar: error: ") and "did you mean simulate?" in err[-1]


def test_unknown_option_before_a_missing_required_one(capsys):
    code, err = fail(["sweep", "--lw", "paper", "--vary", "k4=1:2:2"], capsys)
    assert code == 2 and err[-1].startswith("auvpolar sweep: error: ") and "did you mean --law?" in err[-1]


def test_unknown_option_in_a_subcommand_prints_that_subcommands_usage(capsys):
    code, err = fail(["verify", "--jsn"], capsys)
    assert code == 2
    assert err[0].startswith("usage: auvpolar verify ") and "COMMAND" not in err[0]
    assert err[-1] == "auvpolar verify: error: unrecognized arguments: --jsn (--jsn: did you mean --json?)"


def test_stray_positional_in_a_subcommand_prints_that_subcommands_usage(capsys):
    code, err = fail(["keys", "extra"], capsys)
    assert code == 2 and err[0].startswith("usage: auvpolar keys ")
    assert err[-1] == "auvpolar keys: error: unrecognized arguments: extra"


def test_invalid_choice_names_the_nearest(capsys):
    code, err = fail(["export-fmu", "--law", "paper", "--kind", "contrller", "--out", "x.fmu"], capsys)
    assert code == 2 and err[-1].startswith("auvpolar export-fmu: error: argument --kind: invalid choice")
    assert "did you mean controller?" in err[-1]


def test_no_parser_matches_prefixes():
    ap, sub = cli.parser()
    assert ap.allow_abbrev is False
    assert sorted(sub.choices) == sorted(COMMAND_NAMES)
    assert all(p.allow_abbrev is False for p in sub.choices.values())


def test_top_level_help_lists_every_command_in_whole_sentences(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    for name in COMMAND_NAMES:
        assert re.search(rf"^\s+{re.escape(name)}(\s|$)", out, re.M), name
    description = out.split("\n\n")[1]
    assert description.rstrip().endswith("."), description
    assert "export an FMU" in " ".join(description.split()) and "campaigns" in description
