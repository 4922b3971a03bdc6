"""acceptance.decide: every rule of the decision table, one case each (and its boundaries)."""

from __future__ import annotations

import pytest

from companion.planning import acceptance
from companion.planning.acceptance import Action, Candidate, Optimised, Rules, decide

OK = Candidate(cost=100.0, violation=0.0, dim=6)  # a feasible previous curve
SLIGHT = Candidate(cost=100.0, violation=0.4, dim=6)  # within keep_tolerance 0.5
BAD = Candidate(cost=100.0, violation=3.0, dim=6)  # infeasible
BAD_CLUSTERED = Candidate(cost=100.0, violation=3.0, dim=6, clustered=True)
DUE = Rules(improve_due=True)


def test_validated_when_the_previous_curve_holds_and_no_improvement_is_due():
    for prev in (OK, SLIGHT):
        d = decide(prev, Candidate(1.0, 0.0, 6), None, Rules())
        assert d.action is Action.VALIDATED and d.flags == frozenset() and not d.changes_curve
        assert acceptance.previous_holds(prev, Rules())
    assert not acceptance.previous_holds(OK, DUE) and not acceptance.previous_holds(BAD, Rules())
    # the tolerance is inclusive
    assert decide(Candidate(1.0, 0.5), None, None, Rules()).action is Action.VALIDATED


def test_rebase_onto_a_feasible_fresh_path():
    # previous infeasible: any feasible fresh path, even a longer one
    d = decide(BAD, Candidate(500.0, 0.0, 6), None, Rules())
    assert d.action is Action.REBASE and d.base == "fresh" and d.flags == {"rebased"}
    assert d.changes_curve and not d.previous_feasible
    # previous feasible (improvement due): only a shorter one, by more than the margin
    assert decide(OK, Candidate(99.0, 0.0, 6), None, DUE).action is Action.REBASE
    assert decide(OK, Candidate(100.0 - 1e-7, 0.0, 6), None, DUE).action is Action.SEARCH
    # a fresh path that violates anything at all is not taken
    assert decide(BAD, Candidate(50.0, 1e-9, 6), None, Rules()).action is Action.SEARCH


@pytest.mark.parametrize(
    "prev, fresh, rules, base",
    [
        (BAD_CLUSTERED, Candidate(90.0, 2.0, 6), Rules(), "fresh"),  # violates less
        (BAD_CLUSTERED, Candidate(90.0, 3.0, 6), Rules(), "fresh"),  # ... or equally
        (BAD_CLUSTERED, Candidate(90.0, 9.0, 6), Rules(), "previous"),  # violates more
        (BAD_CLUSTERED, Candidate(90.0, 9.0, 6), Rules(alternate=True), "fresh"),  # alternate
        (BAD, Candidate(90.0, 2.0, 6), Rules(alternate=True), "previous"),  # not clustered
        (BAD_CLUSTERED, Candidate(90.0, 2.0, 0), Rules(), "previous"),  # fresh has no freedom
        (BAD_CLUSTERED, None, Rules(alternate=True), "previous"),  # no fresh path at all
        (Candidate(1.0, 0.0, 6, clustered=True), Candidate(90.0, 2.0, 6), DUE, "previous"),
    ],
)
def test_search_base(prev, fresh, rules, base):
    d = decide(prev, fresh, None, rules)
    assert d.action is Action.SEARCH and d.base == base
    assert ("fresh_base" in d.flags) == (base == "fresh")


def test_no_freedom_keeps_the_previous_curve():
    d = decide(Candidate(1.0, 3.0, dim=0), None, None, Rules())
    assert d.action is Action.NO_FREEDOM
    assert d.flags == {"no_freedom", "infeasible_kept_previous"} and not d.changes_curve
    d = decide(Candidate(1.0, 0.0, dim=0), None, None, DUE)
    assert d.action is Action.NO_FREEDOM and d.flags == {"no_freedom"}


def test_accept_a_feasible_optimum():
    # previous infeasible: any feasible best
    d = decide(BAD, None, Optimised(900.0, 0.0, True), Rules())
    assert d.action is Action.ACCEPT and d.changes_curve and d.flags == frozenset()
    # previous feasible: only a cheaper one than the base
    assert decide(OK, None, Optimised(99.0, 0.0, True), DUE).action is Action.ACCEPT
    d = decide(OK, None, Optimised(100.0, 0.0, True), DUE)
    assert d.action is Action.KEEP and d.flags == frozenset() and d.previous_feasible
    # searched around the fresh path: it is fresh's Delta-chi = 0 the best is measured against
    d = decide(BAD_CLUSTERED, Candidate(90.0, 2.0, 6), Optimised(95.0, 0.0, True), Rules())
    assert d.action is Action.ACCEPT and d.base == "fresh" and d.flags == {"fresh_base"}


def test_best_effort_flies_the_less_violating_curve():
    d = decide(BAD, None, Optimised(120.0, 1.0, False), Rules())
    assert d.action is Action.BEST_EFFORT and d.changes_curve
    assert d.flags == {"infeasible_best_effort"}
    # not less violating, or best effort off: keep, flagged
    for opt, rules in ((Optimised(120.0, 3.0, False), Rules()),
                       (Optimised(120.0, 1.0, False), Rules(best_effort=False))):  # fmt: skip
        d = decide(BAD, None, opt, rules)
        assert d.action is Action.KEEP and d.flags == {"infeasible_kept_previous"}
        assert not d.changes_curve and not d.previous_feasible


def test_keep_a_feasible_previous_curve_when_the_search_finds_nothing_feasible():
    d = decide(OK, None, Optimised(50.0, 0.2, False), DUE)
    assert d.action is Action.KEEP and d.flags == frozenset() and d.previous_feasible


def test_the_decision_before_and_after_the_search_agree_on_the_base():
    prev, fresh = BAD_CLUSTERED, Candidate(90.0, 2.0, 6)
    before = decide(prev, fresh, None, Rules())
    after = decide(prev, fresh, Optimised(95.0, 1.0, False), Rules())
    assert before.base == after.base == "fresh"
    assert after.flags == {"fresh_base", "infeasible_best_effort"}
