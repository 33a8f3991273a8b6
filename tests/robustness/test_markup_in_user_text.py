"""User text (names, paths) reaches stderr verbatim: rich markup and emoji codes are not interpreted.

The error line escapes markup (``[/x]`` prints as is), but emoji codes (``:smile:``) in an error are
still replaced, and user text in the progress lines, the status spinner and the summary tables is
still parsed as markup: a ``[/x]`` there crashes the command with a MarkupError traceback, in the
``sample`` case after the dataset was written.
"""

from __future__ import annotations

import json

import pytest
from robustness_checks import assert_no_partial_files, assert_one_line_error

from tests.conftest import run_cli


@pytest.mark.parametrize("args, verbatim", [
    (["scenario", ":smile:"], ":smile:"),
    (["fit", "--data", "/nonexistent/:fire:/samples.h5"], "/nonexistent/:fire:/samples.h5"),
], ids=["scenario-name", "data-path"])
def test_emoji_codes_in_errors_are_printed_verbatim(tmp_path, args, verbatim) -> None:
    r = run_cli(*args, "--out", str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, verbatim)


def test_markup_in_scenario_name_status_line(tmp_path) -> None:
    r = run_cli("scenario", "[/x]", "--out", str(tmp_path / "out"), timeout=120)
    assert_one_line_error(r, 2, "[/x]", "is not one of")


@pytest.mark.parametrize("resume", [False, True], ids=["table", "resume-log"])
def test_markup_in_out_path(tmp_path, resume) -> None:
    out = tmp_path / "runs[/x]"
    r = run_cli("sample", "--design", "sobol", "--n", "16", "--out", str(out), "--no-plots", "--json",
                *(["--resume"] if resume else []), timeout=120)
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout)["file"] == str(out / "samples.h5")
    assert_no_partial_files(out)
