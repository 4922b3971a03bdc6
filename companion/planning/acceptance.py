"""Which curve a replan flies on: a pure function of (previous, fresh, optimised) -> decision.

Inputs: the previous curve from the cut point on (:class:`Candidate`: cost, summed violation,
free dimensions, whether its control points are clustered), the fresh direct path from the same
cut point to the leg's goal (a :class:`Candidate`, or None when the curve is too short to
rebuild), the optimiser's best (:class:`Optimised`, or None before the optimiser ran) and the
:class:`Rules`. Output: a :class:`Decision`. Pure and deterministic; the planner calls it once
before optimising (to learn whether to and around which base) and once after.

The rules, in order:

1. **validated** — the previous curve holds (violation <= ``keep_tolerance``; re-sampling a
   curve after a cut moves its samples, and centimetres of "violation" found that way must not
   trigger a rescue) and no periodic improvement is due: keep it, no optimisation.
2. **rebase** — the fresh path is feasible and either the previous curve is not or the fresh
   one is shorter: take it. This is the way back from a detour or loop once the conflict is
   gone.
2b. **nothing to improve** (unless ``improve_when_clear``, which the planner sets on every
   ``clear_improve_every``-th improvement step) — an improvement is due, the
   previous curve holds and the fresh path is feasible but not shorter: the direct route is
   clear of every constraint, so the previous curve is already at least as short as any
   conflict-free route a search around it would look for; keep it without searching
   (decision VALIDATED, flag "nothing_to_improve"). Improvement searches are for detours
   whose direct route is blocked.
3. the search base — the previous curve, except that when it is infeasible, its control points
   are clustered and the fresh path has freedom, the search runs around the fresh path
   ("fresh_base") whenever that violates less, and on every other such step anyway
   (``alternate``): a curve shaped by many accepted variations or by the offline leg
   optimisation can have its control points bunched and doubling back, so that every move
   makes a cusp, while the fresh path's are evenly spread. Only for clustered curves: always
   switching made the search lose the conflicts a detour had already solved.
4. **no_freedom** — the base has no free variable: keep the previous curve.
5. **search** — no optimiser result yet: optimise around the base.
6. **accept** — the optimiser's best is feasible and either the previous curve is not or the
   best is cheaper than the base.
7. **best_effort** — previous and best both infeasible, ``best_effort`` on, and the best
   violates less: fly it ("infeasible_best_effort"); keeping a curve that already violates the
   constraints only flies the aircraft deeper into the conflict (``best_effort=False`` keeps
   the paper's rule).
8. **keep** — otherwise keep the previous curve.

A decision that keeps an infeasible previous curve (no_freedom, keep) is flagged
"infeasible_kept_previous".
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Action", "Candidate", "Optimised", "Rules", "Decision", "decide", "previous_holds"]

REBASE_MARGIN = 1e-6  # the fresh path must be this much cheaper (cost units) to replace a
ACCEPT_MARGIN = 1e-9  # feasible previous curve; the optimiser's best likewise


class Action(enum.Enum):
    VALIDATED = "validated"
    REBASE = "rebase"
    NO_FREEDOM = "no_freedom"
    SEARCH = "search"
    ACCEPT = "accept"
    BEST_EFFORT = "best_effort"
    KEEP = "keep"


@dataclass(frozen=True)
class Candidate:
    """A curve from the cut point evaluated at Delta-chi = 0: cost, summed violation
    (sum(max(g, 0))), free dimensions of a search around it, clustered control points."""

    cost: float
    violation: float
    dim: int = 0
    clustered: bool = False

    @property
    def feasible(self) -> bool:
        """Strictly feasible: no constraint violated at all."""
        return self.violation == 0.0


@dataclass(frozen=True)
class Optimised:
    """The optimiser's best: cost, summed violation, feasible (violation 0)."""

    cost: float
    violation: float
    feasible: bool


@dataclass(frozen=True)
class Rules:
    keep_tolerance: float = 0.5  # the previous curve holds up to this summed violation
    best_effort: bool = True  # both infeasible: fly the less-violating one
    improve_due: bool = False  # a periodic improvement step with traffic in view
    alternate: bool = False  # every other infeasible step: search around the fresh path
    improve_when_clear: bool = True  # False: rule 2b (no improvement search when the fresh
    # path is feasible and not shorter)


@dataclass(frozen=True)
class Decision:
    action: Action
    base: str = "previous"  # the curve searched around: "previous" or "fresh"
    flags: frozenset[str] = frozenset()
    previous_feasible: bool = True

    @property
    def changes_curve(self) -> bool:
        """The current curve is replaced (by the fresh path or the optimiser's best)."""
        return self.action in (Action.REBASE, Action.ACCEPT, Action.BEST_EFFORT)


def previous_holds(previous: Candidate, rules: Rules) -> bool:
    """Rule 1: keep the previous curve without looking any further."""
    return previous.violation <= rules.keep_tolerance and not rules.improve_due


def decide(
    previous: Candidate,
    fresh: Candidate | None,
    optimised: Optimised | None,
    rules: Rules,
) -> Decision:
    """The decision for one replan (module docstring, rules 1-8)."""
    feasible0 = previous.violation <= rules.keep_tolerance
    if previous_holds(previous, rules):
        return Decision(Action.VALIDATED, previous_feasible=True)
    if (
        fresh is not None
        and fresh.feasible
        and (not feasible0 or fresh.cost < previous.cost - REBASE_MARGIN)
    ):
        return Decision(Action.REBASE, "fresh", frozenset({"rebased"}), feasible0)
    if feasible0 and not rules.improve_when_clear and fresh is not None and fresh.feasible:
        return Decision(Action.VALIDATED, flags=frozenset({"nothing_to_improve"}))
    flags: set[str] = set()
    base = previous
    if (
        fresh is not None
        and not feasible0
        and fresh.dim
        and previous.clustered
        and (fresh.violation <= previous.violation or rules.alternate)
    ):
        base = fresh
        flags.add("fresh_base")
    name = "fresh" if base is fresh else "previous"
    kept = set() if feasible0 else {"infeasible_kept_previous"}
    if base.dim == 0:
        return Decision(
            Action.NO_FREEDOM, name, frozenset(flags | {"no_freedom"} | kept), feasible0
        )
    if optimised is None:
        return Decision(Action.SEARCH, name, frozenset(flags), feasible0)
    if optimised.feasible and (not feasible0 or optimised.cost < base.cost - ACCEPT_MARGIN):
        return Decision(Action.ACCEPT, name, frozenset(flags), feasible0)
    if not feasible0 and rules.best_effort and optimised.violation < previous.violation:
        flags.add("infeasible_best_effort")
        return Decision(Action.BEST_EFFORT, name, frozenset(flags), feasible0)
    return Decision(Action.KEEP, name, frozenset(flags | kept), feasible0)
