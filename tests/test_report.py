"""The robustness table's censored cells: '> N', and one footnote on the Markov estimate."""

from __future__ import annotations

from deadbeat_cli.report import NO_PATH_MARK, robustness_footnotes, robustness_markdown, robustness_rows


def _cell(falls: int, ci: tuple[float, float], mean: float | None = None, markov: bool = False,
          markov_mfpt: float | None = None) -> dict:
    return {"falls": falls, "ci95": list(ci), "mean_steps_to_failure": mean, "markov": markov,
            "markov_mfpt": markov_mfpt, "rms_error_pct": 1.0, "energy_per_step": 100.0,
            "cost_of_transport": 0.2}


def _summary(cells: dict[str, list[dict]]) -> dict:
    basin = {"one_step": [-1.5, -0.9], "n_step": [-1.6, -0.8], "steps": 5}
    return {"controllers": {c: {"sensor": v, "basin": basin} for c, v in cells.items()},
            "magnitudes": {"sensor": [0.05, 0.1]}, "max_steps": 100, "walks": 20,
            "reference_speed": -1.1148, "units": {"push": "N s", "sensor": "rad/s", "mismatch": "-"},
            "gait": {"energy_per_step": 100.0, "cost_of_transport": 0.2}}


def test_censored_cells_say_more_than_n_and_the_footnote_is_said_once():
    s = _summary({"deadbeat": [_cell(0, (668, float("inf")), markov=True), _cell(3, (40, 120), 68)],
                  "nominal": [_cell(0, (668, float("inf")), markov=True),
                              _cell(0, (668, float("inf")), markov=True, markov_mfpt=2.1e4)]})
    rows = robustness_rows(s)
    assert rows[0][2:] == [f"> 668 {NO_PATH_MARK}", f"> 668 {NO_PATH_MARK}"]
    assert rows[1][2:] == ["68 [40, 120]", "> 668 (Markov 2.1e+04)"]
    text = robustness_markdown(s)
    assert text.count("no sampled path from the gait leads to a fall") == 1
    assert text.count("'> N': no walk fell") == 1


def test_no_footnote_without_a_censored_cell():
    s = _summary({"deadbeat": [_cell(2, (10, 50), 20), _cell(3, (40, 120), 68)]})
    assert robustness_footnotes(s) == []
    assert NO_PATH_MARK not in robustness_markdown(s) and "'> N': no walk fell" not in robustness_markdown(s)


def test_a_finite_markov_estimate_needs_no_mark():
    s = _summary({"deadbeat": [_cell(0, (668, float("inf")), markov=True, markov_mfpt=5e3),
                               _cell(1, (20, 500), 90)]})
    notes = robustness_footnotes(s)
    assert len(notes) == 2 and NO_PATH_MARK not in "".join(notes)
