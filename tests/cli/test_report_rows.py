"""The reproduction table compares the valid count with the paper's only on the paper's grid."""

from __future__ import annotations

from deadbeat_cli.report import reproduction_rows


def test_valid_count_is_compared_with_the_paper_only_on_its_grid() -> None:
    grid = reproduction_rows({"stages": {"sample": {"valid": 313, "n": 891, "design": "grid"}}})
    assert grid == [("valid steps on the 891 grid", "242", "313", "+71")]
    sobol = reproduction_rows({"stages": {"sample": {"valid": 2377, "n": 4096, "design": "sobol"}}})
    assert sobol == [("valid steps of 4096 (sobol)", "242 of 891", "2377", "")]
