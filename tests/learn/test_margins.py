"""Failure margins (sim.fast.MARGINS) and the valid-region model built on them
(learn.viability.MarginClassifier), which the adaptive design uses by default."""

from __future__ import annotations

import numpy as np
import pytest

from deadbeat_cli.config import Config
from deadbeat_cli.learn.adaptive import _as_box
from deadbeat_cli.learn.designs import random_design, sample_box
from deadbeat_cli.learn.viability import (
    MarginClassifier,
    ValidRegionClassifier,
    classifier_scores,
    distilled_classifier,
)
from deadbeat_cli.sim.build import build
from deadbeat_cli.sim.fast import MARGINS, CompiledPlant
from deadbeat_cli.sim.step import Failure

BOX3 = sample_box(Config().sample)


@pytest.fixture(scope="module")
def plant() -> CompiledPlant:
    return CompiledPlant.of(*build(Config()))


@pytest.fixture(scope="module")
def steps(plant):
    X = random_design(BOX3, 800, 7)
    return (X, *plant.failure_margins(X))


def test_a_step_fails_by_flight_or_a_short_swing_exactly_when_its_margin_is_crossed(steps) -> None:
    """The margins are what the guards test: a flight iff a ground force or the foot-strike impulse
    reached zero, a short swing iff the swing time is under the minimum; a valid step has all four,
    each positive."""
    X, failure, M = steps
    assert M.shape == (len(X), len(MARGINS))
    force = np.where(np.isnan(M[:, [0, 2, 3]]), np.inf, M[:, [0, 2, 3]]).min(axis=1)
    flight = failure == int(Failure.FLIGHT)
    short = failure == int(Failure.SWING_TOO_SHORT)
    ok = failure == int(Failure.OK)
    assert flight.sum() > 50 and short.sum() > 50 and ok.sum() > 150  # the box holds all three
    assert np.all(force[flight] <= 0.0) and np.all(force[~flight] > 0.0)
    assert np.all(M[short, 1] < 0.0) and np.all(M[ok, 1] > 0.0)
    assert np.all(np.isfinite(M[ok])) and np.all(M[ok] > 0.0)
    # a short swing ends the step before the foot-strike: no impulse, no phase B
    assert np.all(np.isnan(M[short][:, [2, 3]]))


def test_margins_place_the_valid_region_better_than_pass_fail_outcomes(plant) -> None:
    """From the same 200 random steps, the margin GPs classify 2,000 others more accurately than
    the pass/fail SVM (measured: 0.985 against 0.935)."""
    box = _as_box(BOX3)
    train, test = random_design(BOX3, 200, 11), random_design(BOX3, 2000, 12)
    f_train, m_train = plant.failure_margins(train)
    valid = plant.failure_margins(test)[0] == int(Failure.OK)
    p_margin = MarginClassifier(box, seed=0).fit(train, f_train, m_train).probability(test)
    p_svm = ValidRegionClassifier(box, seed=0).fit(train, f_train == 0).probability(test)
    assert np.all((p_margin >= 0.0) & (p_margin <= 1.0))
    accuracy = {k: float(np.mean((p >= 0.5) == valid)) for k, p in (("margins", p_margin),
                                                                     ("svm", p_svm))}
    assert accuracy["margins"] > 0.96 and accuracy["margins"] > accuracy["svm"], accuracy


def test_one_outcome_only_is_refused(steps) -> None:
    X, failure, M = steps
    ok = failure == int(Failure.OK)
    with pytest.raises(ValueError, match="at least 2 valid and 2 failed"):
        MarginClassifier(_as_box(BOX3)).fit(X[ok], failure[ok], M[ok])


def test_the_controllers_svm_learns_the_margin_boundary_by_distillation(plant) -> None:
    """The SVM fitted on 200 random steps plus 2,000 points labelled by the margin model admits
    fewer failing steps at the controller's P >= 0.9, and classifies more correctly, than the SVM
    on the 200 outcomes alone (measured on 2,000 other steps: 0.3 % against 5.7 % false-valid,
    97.1 % against 93.5 % correct)."""
    box = _as_box(BOX3)
    train, test = random_design(BOX3, 200, 11), random_design(BOX3, 2000, 12)
    f_train, m_train = plant.failure_margins(train)
    valid = plant.failure_margins(test)[0] == int(Failure.OK)
    plain = ValidRegionClassifier(box, seed=0).fit(train, f_train == 0)
    distilled = distilled_classifier(box, train, f_train, m_train, seed=0)
    s = {k: classifier_scores(c, test, valid, 0.9) for k, c in (("plain", plain),
                                                                ("distilled", distilled))}
    assert s["distilled"]["accuracy"] > s["plain"]["accuracy"]
    assert s["distilled"]["false_valid_rate"] <= s["plain"]["false_valid_rate"]
