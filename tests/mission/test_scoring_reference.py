"""The vectorised separation and waypoint scoring against the plain per-sample loops.

The oracles below are the loop forms ``mission.scoring`` had before it was vectorised (the
definitions of the module docstring, written out sample by sample). The fast forms must give
the same results to the bit (``repr``), on random tracks with the edge cases that sit on a
tolerance: a sample exactly on a radius, tangent passes, several waypoints in one segment,
a stationary ownship, the band edges, gaps in ``sample_index``, passes at the loss threshold
+- 1e-10 m, and NaN / negative / infinite radii.
"""

import math

import numpy as np
import pytest

from mission.scoring import SEPARATION_TOL_M, separation_episodes, waypoints_reached
from mission.truth import IntruderTrack

# the NaN / infinite cases warn in both forms
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def reference_separation_episodes(own_ne, track, own_down, safe_radius_m, band_m):
    idx = track.sample_index
    rel = track.ned_m[:, :2] - own_ne[idx]
    dz = track.ned_m[:, 2] - own_down[idx]
    inband = np.abs(dz) < band_m
    d = np.hypot(rel[:, 0], rel[:, 1])
    checks = []
    for k in range(len(idx)):
        if k and idx[k] != idx[k - 1] + 1:
            checks.append(None)
        if k and idx[k] == idx[k - 1] + 1 and inband[k] and inband[k - 1]:
            r0, dr = rel[k - 1], rel[k] - rel[k - 1]
            den = float(dr @ dr)
            if den > 0:
                s = -float(r0 @ dr) / den
                if 0.0 < s < 1.0:
                    checks.append((float(np.hypot(*(r0 + s * dr))), True))
        checks.append((float(d[k]), bool(inband[k])))
    episodes = 0
    in_loss = False
    best = math.inf
    for c in checks:
        if c is None or not c[1]:
            in_loss = False
            continue
        best = min(best, c[0])
        loss = c[0] < safe_radius_m - SEPARATION_TOL_M
        if loss and not in_loss:
            episodes += 1
        in_loss = loss
    return episodes, (None if math.isinf(best) else best)


def reference_waypoints_reached(t_s, own_ne, waypoints_ne, radii_m):
    times = []
    j = 0
    n = len(waypoints_ne)
    if n == 0 or len(own_ne) == 0:
        return times
    if np.hypot(*(own_ne[0] - waypoints_ne[0])) <= radii_m[0]:
        times.append(float(t_s[0]))
        j = 1
    for k in range(1, len(own_ne)):
        a, b = own_ne[k - 1], own_ne[k]
        ab = b - a
        s0 = 0.0
        while j < n:
            w, r = waypoints_ne[j], radii_m[j]
            aw = a - w
            qa = float(ab @ ab)
            qb = 2.0 * float(aw @ ab)
            qc = float(aw @ aw) - r * r
            if float(np.hypot(*(a + s0 * ab - w))) <= r:
                s = s0
            elif qa == 0.0:
                break
            else:
                disc = qb * qb - 4 * qa * qc
                if disc < 0:
                    break
                s = (-qb - math.sqrt(disc)) / (2 * qa)
                if s < s0 or s > 1.0:
                    break
            times.append(float(t_s[k - 1] + s * (t_s[k] - t_s[k - 1])))
            j += 1
            s0 = s
        if j >= n:
            break
    return times


def random_track(rng, n):
    kind = rng.integers(6)
    if kind == 0:  # a turning flight at 10 Hz
        v, psi = rng.uniform(0, 30), np.cumsum(rng.normal(0, 0.05, n))
        p = np.cumsum(0.1 * v * np.column_stack([np.cos(psi), np.sin(psi)]), axis=0)
    elif kind == 1:  # integer steps with stationary runs: exact ties
        steps = rng.integers(-3, 4, size=(n, 2)).astype(float)
        steps[rng.random(n) < 0.3] = 0.0
        p = np.cumsum(steps, axis=0)
    elif kind == 2:  # a few long segments
        p = rng.uniform(-200, 200, size=(n, 2)).round(int(rng.integers(0, 3)))
    elif kind == 3:  # a straight line with dyadic steps
        p = np.column_stack([np.arange(n) * 2.0 ** int(rng.integers(-2, 4)), np.zeros(n)])
    elif kind == 4:  # tiny moves
        p = np.cumsum(rng.normal(0, 10.0 ** int(rng.integers(-14, -3)), (n, 2)), axis=0)
    else:  # stationary
        p = np.tile(rng.uniform(-5, 5, 2), (n, 1))
    return p + rng.uniform(-1000, 1000, 2).round()


def random_waypoint_case(rng):
    n = int(rng.integers(1, 60))
    p = random_track(rng, n)
    wps, radii = [], []
    for _ in range(int(rng.integers(0, 7))):
        kind, k = rng.integers(7), int(rng.integers(n))
        if kind == 0:  # a sample exactly on the radius
            w = p[k] + rng.integers(-20, 21, 2)
            r = float(np.hypot(*(p[k] - w)))
        elif kind == 1:  # on a sample (on sample 0: reached at the start)
            w, r = p[k].copy(), float(rng.choice([0.0, 1.0, 5.0, 50.0]))
        elif kind == 2 and n > 1:  # tangent to a segment
            k = int(rng.integers(1, n))
            a, ab = p[k - 1], p[k] - p[k - 1]
            length = np.hypot(*ab)
            normal = np.array([-ab[1], ab[0]]) / length if length > 0 else np.array([0.0, 1.0])
            r = float(rng.choice([0.5, 1.0, 2.0, 10.0]))
            w = a + rng.uniform(0, 1) * ab + r * normal
        elif kind == 3 and n > 1:  # small circles inside one segment
            k = int(rng.integers(1, n))
            w, r = p[k - 1] + rng.uniform(0, 1) * (p[k] - p[k - 1]), float(rng.uniform(0, 3))
        elif kind == 4:
            w, r = p[k] + rng.normal(0, 30, 2), float(rng.uniform(0, 40))
        elif kind == 5:  # radii the quadratic sees differently from the distance test
            w, r = p[k] + rng.normal(0, 5, 2), float(rng.choice([-5.0, -0.0, np.nan, np.inf]))
        else:
            w, r = p[k] + rng.integers(-5, 6, 2), float(rng.integers(0, 6))
        wps.append(w)
        radii.append(r)
    t = np.cumsum(rng.uniform(0.05, 0.2, n)) if rng.random() < 0.5 else np.arange(n) * 0.1
    return t, p, np.array(wps, float).reshape(-1, 2), np.array(radii, float)


def random_separation_case(rng):
    n = int(rng.integers(1, 80))
    own = random_track(rng, n)
    down = -120.0 + rng.choice([0.0, 1.0]) * rng.normal(0, 10, n)
    band = float(rng.choice([30.0, 10.0, 0.0, 1e9]))
    safe_r = float(rng.choice([50.0, 10.0, 1.0, 0.0]))
    thr = safe_r - SEPARATION_TOL_M
    idx = np.flatnonzero(rng.random(n) < rng.choice([1.0, 0.9, 0.5]))
    m = len(idx)
    kind = rng.integers(7)
    if kind == 0:  # a straight pass at an offset on / around the threshold
        off = safe_r + float(rng.choice([0.0, 1e-6, -1e-6, 2e-6, 0.5, -0.5, -1e-6 - 1e-10]))
        t = np.arange(m) * 0.1 - rng.uniform(0, m * 0.1)
        rel = np.column_stack([t * rng.uniform(-50, 50) + rng.uniform(-1, 1), np.full(m, off)])
    elif kind == 1:  # integer offsets: samples exactly at R
        rel = rng.integers(-safe_r - 3, safe_r + 4, (m, 2)).astype(float)
    elif kind == 2:  # no relative motion
        rel = np.tile(rng.uniform(-2 * safe_r - 1, 2 * safe_r + 1, 2), (m, 1))
    elif kind == 3:  # a random walk in and out
        rel = np.cumsum(rng.normal(0, safe_r / 3 + 1, (m, 2)), axis=0)
        rel += rng.uniform(-safe_r, safe_r, 2)
    elif kind == 4:  # a deep pass, then one just inside / outside the threshold
        h = m // 2
        off = thr + float(rng.choice([-1e-10, -1e-12, 0.0, 1e-10]))
        v = rng.uniform(5, 50)
        t1 = np.arange(h) * 0.1 - rng.uniform(0, h * 0.1)
        t2 = np.arange(m - h) * 0.1 - rng.uniform(0, (m - h) * 0.1)
        rel = np.vstack([np.column_stack([v * t1, np.full(h, safe_r / 2)]),
                         np.column_stack([v * t2, np.full(m - h, off)])])  # fmt: skip
    elif kind == 5:  # a slow pass: the closest approach barely under its interval's ends
        sp = float(rng.choice([1e-3, 1e-4, 1e-5]))
        off = safe_r + float(rng.choice([0.0, -1e-6, -1e-6 - 1e-10, 3.0]))
        rel = np.column_stack([(np.arange(m) - m / 2 + rng.uniform(0, 1)) * sp, np.full(m, off)])
    else:  # a tangent pass at the threshold or at R
        off = safe_r - float(rng.choice([SEPARATION_TOL_M, 0.0]))
        rel = np.column_stack([np.linspace(-20, 20, m) + rng.uniform(-1, 1), np.full(m, off)])
    dz = rng.choice([band, -band, band / 2, band + 1e-9, band - 1e-9], size=m)
    dz = rng.choice([1.0, 0.0]) * dz * rng.choice([1.0, 0.5, 1.0 + 1e-16], size=m)
    ned = np.column_stack([own[idx] + rel, down[idx] + dz])
    if rng.random() < 0.05 and m:
        ned[rng.integers(m), rng.integers(3)] = rng.choice([np.nan, np.inf])
    if rng.random() < 0.1 and m > 2:  # a repeated sample index (a break)
        idx = idx.copy()
        idx[rng.integers(1, m)] = idx[rng.integers(m)]
        if rng.random() < 0.5:
            idx = np.sort(idx)
    track = IntruderTrack(0xA1, "T", np.zeros(m), ned, np.zeros((m, 3)), idx)
    return own, track, down, safe_r, band


@pytest.mark.parametrize("seed", range(3))
def test_waypoints_reached_is_the_per_sample_loop_to_the_bit(seed):
    rng = np.random.default_rng(1000 + seed)
    reached = 0
    for _ in range(500):
        case = random_waypoint_case(rng)
        expected = reference_waypoints_reached(*case)
        assert repr(waypoints_reached(*case)) == repr(expected)
        reached += len(expected)
    assert reached > 300  # the cases do reach waypoints


@pytest.mark.parametrize("seed", range(3))
def test_separation_episodes_is_the_per_sample_loop_to_the_bit(seed):
    rng = np.random.default_rng(2000 + seed)
    episodes = 0
    for _ in range(500):
        case = random_separation_case(rng)
        expected = reference_separation_episodes(*case)
        got = separation_episodes(*case)
        assert repr(got) == repr(expected)
        assert type(got[0]) is int
        episodes += expected[0]
    assert episodes > 300  # the cases do have losses


def test_long_flight_with_passes_and_waypoints():
    """A 8000-sample flight: several waypoints and intruder passes, one reached in a gap."""
    rng = np.random.default_rng(7)
    t = np.arange(8000) * 0.1
    psi = np.cumsum(rng.normal(0, 0.02, len(t)))
    own = np.cumsum(2.3 * np.column_stack([np.cos(psi), np.sin(psi)]), axis=0)
    wps = own[[0, 900, 901, 2500, 5000, 7999]] + rng.normal(0, 10, (6, 2))
    radii = np.array([30.0, 20.0, 20.0, 15.0, 5.0, 50.0])
    assert repr(waypoints_reached(t, own, wps, radii)) == repr(
        reference_waypoints_reached(t, own, wps, radii)
    )
    down = np.full(len(t), -120.0)
    idx = np.concatenate([np.arange(0, 3000), np.arange(3100, 8000)])
    ned = np.column_stack([own[idx] + rng.normal(0, 1, (len(idx), 2)).cumsum(axis=0),
                           down[idx] + rng.normal(0, 20, len(idx))])  # fmt: skip
    track = IntruderTrack(0xA1, "T", t[idx], ned, np.zeros((len(idx), 3)), idx)
    expected = reference_separation_episodes(own, track, down, 50.0, 30.0)
    assert expected[0] > 10
    assert repr(separation_episodes(own, track, down, 50.0, 30.0)) == repr(expected)
