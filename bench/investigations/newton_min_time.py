"""Min-time by Newton's method on the active limits: an investigation, not the product's
search (optimal.minimum_time, SLSQP in physical.py), kept to rerun the look.

What it tried: the problem of physical.py solved by Newton's method with exact second
derivatives, aiming at 500 us for a min-time plan. What it found (doc/performance.md,
"Newton's method on the active limits"): from a start in its basin it ends on the KKT
point to rounding in 3-8 iterations. Its two starts alone end in another phase's basin in
18 of 80 random cases (up to 0.55 % longer than the product's search); hopping each
phase's ratio to the other basins finds them (200 cases: none longer, two shorter, by
7.9e-5 and 1.2e-5, where SLSQP stops early). But an iteration costs 250-350 us of Python
(each limit's branches with their curvature, 13-20 us per numpy solve of a 5 x 5 to
10 x 10 system), and with the hops Table I takes 27 iterations: 7-8 ms, 0.7 x the
product's search (3 ms without the hops). 500 us needs the iteration near 20 us:
compiled code.

Run: .venv/bin/python bench/investigations/newton_min_time.py [--seeds 1,2] [--cases 40]
     [--no-hops]

Min-time over the four-parameter family by Newton's method on the active limits.

Variables z = (u, x_a, r_a, x_d, r_d): the cruise velocity V = e^u and, per phase, its
width h = e^x and its ratio r (family.py). With the problem of physical.py,

    T = d e^-u + sum (1 - r) e^x                                              (1)
    u + log m(e^-x, r) - log B <= 0, each branch m of each limit's peak        (2)
    u + log(sum r e^x) - log d <= 0, the cruise                                (3)
    2/5 <= r <= 1                                                              (4)

(branch_curvatures, below, gives each branch with its first and second derivatives).
u enters (2) and (3) with slope 1, so lowering u by the largest excess restores all of
them at once: every iterate is feasible, and T itself measures progress. Each iteration
solves the quadratic model of (1) with the Hessian of the Lagrangian over the linearised
(2)-(4) inside a trust region, by a primal active-set method that exchanges dependent
constraints (two ends of the jerk tie at r = 1/2, velocity and voltage branches at 3/5),
and steps back along the way until the restored T falls. It ends on the KKT point to
rounding in 3-8 iterations from a start in its basin.

The basins are the phases' binding limits (ratios near 0.55-0.58 where torque or
acceleration binds, 3/5 and 0.64-0.72 where voltage does, 1/2 where jerk does): from the
best of two starts, each phase's ratio hops to the other basins (RATIO_HOPS), each hop
tried for HOP_TRIAL iterations and followed only if it comes within HOP_MARGIN.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import time
from pathlib import Path
from typing import NamedTuple, Optional

import numpy as np

from cover_planner import optimal, physical
from cover_planner.limits import Limits
from cover_planner.motor import MotorParameters

from cover_planner.family import Shape
from cover_planner.phase_limits import peak_polynomials, branch_curvature, inner_extrema

#: branch_curvatures: an extremum this close to an end is the same constraint as the end
#: to second order, and merges with it
MERGED_GAP = 0.02
#: a ratio's range (family.RATIO_RANGE): constraint (4)
LEAST_RATIO, MOST_RATIO = 0.4, 1.0
#: constraints within this of their bound start in the working set
NEAR = 1e-9
#: the trust region: largest step in u, x_a, r_a, x_d, r_d
REACH = (0.5, 0.5, 0.05, 0.5, 0.05)
MAX_ITERATIONS = 40
#: a step this small (in every variable) has converged
SETTLED = 1e-14
#: active-set steps per quadratic model, at most
QP_STEPS = 12
#: ratios a converged phase hops to, iterations a hop is tried for, and how close it must
#: come to the best to be followed to its end
RATIO_HOPS = (0.5, 0.5775, 0.68)
HOP_TRIAL = 2
HOP_MARGIN = 0.01
HOP_ROUNDS = 3

#: the trust region's rows (-reach + p_j <= 0 and -reach - p_j <= 0), by key
TRUST = {('reach', j, side): None for j in range(5) for side in (1.0, -1.0)}
#: keys of the constraints: (phase, limit index, branch kind), CRUISE, or (RATIO, phase, side)
CRUISE = 'cruise'
RATIO = 'ratio'


class Row(NamedTuple):
    """One constraint c + g . p <= 0 at z, and its Hessian in the phase's (x, r), or the
    cruise's 4 x 4 in (x_a, r_a, x_d, r_d), or None (linear)."""

    value: float
    gradient: tuple
    hessian: Optional[tuple]


TRUST = {key: Row(-REACH[key[1]], tuple(key[2] if i == key[1] else 0.0 for i in range(5)),
                  None) for key in TRUST}


class Local(NamedTuple):
    """Where a local search ended: z, its duration (1), iterations, multipliers."""

    z: list
    duration: float
    iterations: int
    multipliers: dict


def rows(problem, z: list) -> dict:
    """Every constraint (2)-(4) at z, by key."""
    u = z[0]
    found = {}
    for phase in (0, 1):
        x, r = z[1 + 2 * phase], z[2 + 2 * phase]
        q = math.exp(-x)
        for index, (_, log_bound, terms) in enumerate(problem.limits):
            for kind, m, m_q, m_r, m_qq, m_qr, m_rr in branch_curvatures(terms[phase], q, r):
                # log m in (x, r), x = -log q
                l_x, l_r = -q * m_q / m, m_r / m
                gradient = (1.0, l_x, l_r, 0.0, 0.0) if phase == 0 else \
                    (1.0, 0.0, 0.0, l_x, l_r)
                hessian = (phase, (q * q * m_qq + q * m_q) / m - l_x * l_x,
                           -q * m_qr / m - l_x * l_r, m_rr / m - l_r * l_r)
                found[(phase, index, kind)] = Row(u + math.log(m) - log_bound, gradient,
                                                  hessian)
    found[CRUISE] = _cruise(problem, z)
    for phase in (0, 1):
        r = z[2 + 2 * phase]
        low, high = [0.0] * 5, [0.0] * 5
        low[2 + 2 * phase], high[2 + 2 * phase] = -1.0, 1.0
        found[(RATIO, phase, 0)] = Row(LEAST_RATIO - r, tuple(low), None)
        found[(RATIO, phase, 1)] = Row(r - MOST_RATIO, tuple(high), None)
    return found


def _cruise(problem, z: list) -> Row:
    """(3): S = r_a h_a + r_d h_d, the distance the phases cover over V; its Hessian is
    built from (h_a, h_d, r_a, r_d) where a multiplier needs it (_cruise_hessian)."""
    h_a, h_d = math.exp(z[1]), math.exp(z[3])
    total = z[2] * h_a + z[4] * h_d
    return Row(z[0] + math.log(total / problem.distance),
               (1.0, z[2] * h_a / total, h_a / total, z[4] * h_d / total, h_d / total),
               (CRUISE, h_a, h_d, z[2], z[4]))


def _cruise_hessian(h_a: float, h_d: float, r_a: float, r_d: float) -> np.ndarray:
    """The Hessian of log S in (x_a, r_a, x_d, r_d)."""
    covered = np.array([r_a * h_a, h_a, r_d * h_d, h_d])  # dS / d(x_a, r_a, x_d, r_d)
    total = covered[0] + covered[2]
    second = np.array([[covered[0], covered[1], 0.0, 0.0], [covered[1], 0.0, 0.0, 0.0],
                       [0.0, 0.0, covered[2], covered[3]], [0.0, 0.0, covered[3], 0.0]])
    g = covered / total
    return second / total - np.outer(g, g)


def _excess(found: dict) -> float:
    """The largest excess of (2) and (3): what u must fall by."""
    return max(row.value for key, row in found.items()
               if not (isinstance(key, tuple) and key[0] == RATIO))


def _lowered(found: dict, excess: float) -> dict:
    """found at u lowered by excess: (2) and (3) fall by it, (4) stays."""
    return {key: (row if isinstance(key, tuple) and key[0] == RATIO else
                  Row(row.value - excess, row.gradient, row.hessian))
            for key, row in found.items()}


def duration(problem, z: list) -> float:
    """(1)."""
    return problem.distance * math.exp(-z[0]) + (1.0 - z[2]) * math.exp(z[1]) + \
        (1.0 - z[4]) * math.exp(z[3])


def _objective(problem, z: list) -> tuple[np.ndarray, np.ndarray]:
    """The gradient and Hessian of (1)."""
    cruise, h_a, h_d = problem.distance * math.exp(-z[0]), math.exp(z[1]), math.exp(z[3])
    gradient = np.array([-cruise, (1.0 - z[2]) * h_a, -h_a, (1.0 - z[4]) * h_d, -h_d])
    hessian = np.zeros((5, 5))
    hessian[0, 0] = cruise
    hessian[1, 1], hessian[1, 2], hessian[2, 1] = (1.0 - z[2]) * h_a, -h_a, -h_a
    hessian[3, 3], hessian[3, 4], hessian[4, 3] = (1.0 - z[4]) * h_d, -h_d, -h_d
    return gradient, hessian


def _lagrangian_hessian(objective: np.ndarray, found: dict, multipliers: dict) -> np.ndarray:
    """The objective's Hessian plus each working constraint's, times its multiplier."""
    hessian = objective.tolist()
    for key, weight in multipliers.items():
        row = found.get(key)
        if row is None or row.hessian is None or weight == 0.0:
            continue
        if key == CRUISE:
            extra = _cruise_hessian(*row.hessian[1:]).tolist()
            for i in range(4):
                line = hessian[1 + i]
                for j in range(4):
                    line[1 + j] += weight * extra[i][j]
        else:
            phase, h_xx, h_xr, h_rr = row.hessian
            i = 1 + 2 * phase
            hessian[i][i] += weight * h_xx
            hessian[i][i + 1] += weight * h_xr
            hessian[i + 1][i] += weight * h_xr
            hessian[i + 1][i + 1] += weight * h_rr
    return np.array(hessian)


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


def _equality_step(hessian: np.ndarray, gradient: np.ndarray, normals: list,
                   values: list) -> tuple[np.ndarray, np.ndarray]:
    """Least g p + p H p / 2 with the working constraints' linearisations at 0 (A p = -c),
    and the multipliers: the KKT system, or where it is singular or its curvature is not
    positive, the null-space step with H shifted to positive curvature there."""
    count = len(normals)
    if count <= 5:
        kkt = np.zeros((5 + count, 5 + count))
        kkt[:5, :5] = hessian
        if count:
            a = np.array(normals)
            kkt[:5, 5:], kkt[5:, :5] = a.T, a
        try:
            solution = np.linalg.solve(kkt, np.concatenate((-gradient, -np.array(values))))
        except np.linalg.LinAlgError:
            solution = None
        if solution is not None:
            step = solution[:5]
            if count == 5 or float(step @ hessian @ step) > 0.0:
                return step, solution[5:]
    return _null_space_step(hessian, gradient, np.array(normals).reshape(count, 5),
                            np.array(values))


def _null_space_step(hessian, gradient, a, c) -> tuple[np.ndarray, np.ndarray]:
    """_equality_step through the SVD of A: the least-norm step onto A p = -c, then Newton
    in A's null space with H shifted until positive definite there."""
    if len(a) == 0:
        normal, basis = np.zeros(5), np.eye(5)
        left = singular = right = np.zeros((0, 0))
    else:
        left, singular, right = np.linalg.svd(a)
        rank = int(np.sum(singular > 1e-10 * singular[0]))
        left, singular, basis = left[:, :rank], singular[:rank], right[rank:].T
        right = right[:rank]
        normal = -right.T @ ((left.T @ c) / singular)
    step = normal
    if basis.shape[1]:
        reduced = basis.T @ hessian @ basis
        eigenvalues, vectors = np.linalg.eigh(reduced)
        shift = max(0.0, 1e-8 * max(float(np.abs(eigenvalues).max()), 1.0) -
                    float(eigenvalues.min()))
        rhs = basis.T @ (gradient + hessian @ normal)
        step = normal - basis @ (vectors @ ((vectors.T @ rhs) / (eigenvalues + shift)))
    if len(a) == 0:
        return step, np.zeros(0)
    return step, -left @ ((right @ (gradient + hessian @ step)) / singular)


def _quadratic_step(hessian: np.ndarray, gradient: np.ndarray, found: dict,
                    working: list) -> tuple[np.ndarray, list, np.ndarray]:
    """Least g p + p H p / 2 over every linearised constraint c + a p <= 0 of found and the
    trust region, from p = 0 with the working set (primal active set: add the constraint
    that blocks a step, drop the one of most negative multiplier at the model's minimum
    on the set)."""
    every = dict(found)
    every.update(TRUST)
    items = list(every.items())
    step = np.zeros(5)
    at = [0.0] * 5
    working = [key for key in working if key in every]
    multipliers = np.zeros(0)
    for _ in range(QP_STEPS):
        rows_now = [every[key] for key in working]
        values = [row.value + _dot(row.gradient, at) for row in rows_now]
        direction, multipliers = _equality_step(hessian, gradient + hessian @ step,
                                                [row.gradient for row in rows_now], values)
        along = direction.tolist()
        if max(map(abs, along)) <= 1e-12 * max(1.0, max(map(abs, at))):
            if len(multipliers) == 0 or multipliers.min() >= -1e-12:
                break
            working.pop(int(np.argmin(multipliers)))
            continue
        fraction, blocking = 1.0, None
        d0, d1, d2, d3, d4 = along
        p0, p1, p2, p3, p4 = at
        for key, (value, g, _) in items:
            slope = g[0] * d0 + g[1] * d1 + g[2] * d2 + g[3] * d3 + g[4] * d4
            if slope > 0.0:
                room = -(value + g[0] * p0 + g[1] * p1 + g[2] * p2 + g[3] * p3 + g[4] * p4)
                if room < fraction * slope and key not in working:
                    fraction, blocking = max(room / slope, 0.0), key
        step = step + fraction * direction
        at = step.tolist()
        if blocking is not None:
            _exchange(working, every, blocking, multipliers)
        elif len(multipliers) == 0 or multipliers.min() >= -1e-12:
            break
        else:
            working.pop(int(np.argmin(multipliers)))
    return step, working, multipliers


def _exchange(working: list, found: dict, blocking, multipliers: np.ndarray) -> None:
    """Add blocking to the working set; where its gradient is a combination sum a_j g_j of
    the set's, first remove the j with a_j > 0 of least multiplier / a_j (degeneracy)."""
    if working and _dependent([found[key].gradient for key in working],
                              found[blocking].gradient):
        normals = np.array([found[key].gradient for key in working])
        weights = np.linalg.lstsq(normals.T, np.array(found[blocking].gradient),
                                  rcond=None)[0]
        known = multipliers if len(multipliers) == len(working) else np.zeros(len(working))
        ratios = [(known[j] / weights[j], j) for j in range(len(working))
                  if weights[j] > 1e-12]
        if ratios:
            working.pop(min(ratios)[1])
    working.append(blocking)


def _dependent(normals: list, gradient: tuple) -> bool:
    """Whether gradient lies in the span of normals (Gram-Schmidt, relative 1e-9)."""
    basis: list = []
    for normal in normals:
        residual = _residual(normal, basis)
        size = math.sqrt(_dot(residual, residual))
        if size > 1e-12:
            basis.append([v / size for v in residual])
    residual = _residual(gradient, basis)
    return math.sqrt(_dot(residual, residual)) <= 1e-9 * math.sqrt(_dot(gradient, gradient))


def _residual(vector, basis: list) -> list:
    residual = list(vector)
    for b in basis:
        along = _dot(residual, b)
        residual = [r - along * v for r, v in zip(residual, b)]
    return residual


def _seeded(found: dict) -> list:
    """The first working set: the constraints within NEAR of their bound and each phase's
    most binding limit (at the optimum every phase has one), independent ones only."""
    near = [key for key, row in found.items() if row.value >= -NEAR]
    for phase in (0, 1):
        own = [key for key in found if isinstance(key, tuple) and key[0] == phase]
        tightest = max(own, key=lambda key: found[key].value)
        if tightest not in near:
            near.append(tightest)
    working: list = []
    basis: list = []
    for key in sorted(near, key=lambda key: -found[key].value):
        gradient = found[key].gradient
        residual = _residual(gradient, basis)
        size = math.sqrt(_dot(residual, residual))
        if size > 1e-9 * math.sqrt(_dot(gradient, gradient)):
            basis.append([r / size for r in residual])
            working.append(key)
    return working


def local(problem, z: list, iterations: int = MAX_ITERATIONS) -> Local:
    """Newton's method from z (u lowered until feasible), for at most iterations."""
    z = list(z)
    found = rows(problem, z)
    excess = _excess(found)
    z[0] -= excess
    found = _lowered(found, excess)
    working = _seeded(found)
    total = duration(problem, z)
    scale = 1.0 / total
    gradient, hessian = _objective(problem, z)
    normals = np.array([found[key].gradient for key in working])
    first = np.linalg.lstsq(normals.T, -gradient * scale, rcond=None)[0]
    multipliers = {key: max(float(v), 0.0) for key, v in zip(working, first)}
    done = 0
    for done in range(1, iterations + 1):
        model = _lagrangian_hessian(hessian * scale, found, multipliers)
        step, working, weights = _quadratic_step(model, gradient * scale, found, working)
        multipliers = {key: max(float(v), 0.0) for key, v in zip(working, weights)
                       if key in found}
        working = [key for key in working if key in found]
        if float(np.abs(step).max()) < SETTLED:
            break
        for _ in range(10):
            trial = [a + b for a, b in zip(z, step.tolist())]
            trial_rows = rows(problem, trial)
            excess = _excess(trial_rows)
            trial[0] -= excess
            trial_total = duration(problem, trial)
            if trial_total <= total * (1.0 + 1e-15):
                break
            step = 0.5 * step
        else:
            break
        moved = max(abs(a - b) for a, b in zip(trial, z))
        z, total = trial, trial_total
        found = _lowered(trial_rows, excess)
        gradient, hessian = _objective(problem, z)
        if moved < 1e-15:
            break
    return Local(z, total, done, multipliers)


def start(problem, shape: Shape) -> list:
    """z of the shape at the duration at which its most binding limit holds (Newton in
    log t: a kinematic limit's excess falls with slope order + 1, a motor one's nearly)."""
    log_t = 0.0
    for _ in range(3):
        z = _shape_point(problem, shape, math.exp(log_t))
        found = rows(problem, z)
        tightest = max((row for key, row in found.items()
                        if isinstance(key, tuple) and key[0] in (0, 1)),
                       key=lambda row: row.value)
        step = tightest.value / (1.0 - tightest.gradient[1] - tightest.gradient[3])
        log_t += step
        if abs(step) < 1e-3:
            break
    return _shape_point(problem, shape, math.exp(log_t))


def _shape_point(problem, shape: Shape, t3: float) -> list:
    return [math.log(shape.velocity * problem.distance / t3), math.log(shape.accel_width * t3),
            shape.accel_ratio, math.log(shape.decel_width * t3), shape.decel_ratio]


def hopped(problem, best: Local) -> Local:
    """best, or better: each phase's ratio moved to each of RATIO_HOPS (HOP_TRIAL
    iterations, then to the end where within HOP_MARGIN), HOP_ROUNDS times at most."""
    for _ in range(HOP_ROUNDS):
        improved = None
        for index in (2, 4):
            for ratio in RATIO_HOPS:
                if abs(ratio - best.z[index]) < 0.05:
                    continue
                z = list(best.z)
                z[index] = ratio
                trial = local(problem, z, HOP_TRIAL)
                if trial.duration > best.duration * (1.0 + HOP_MARGIN) or \
                        _same_basin(trial.z, best.z):
                    continue
                trial = local(problem, trial.z)
                if trial.duration < best.duration * (1.0 - 1e-12) and \
                        (improved is None or trial.duration < improved.duration):
                    improved = trial
        if improved is None:
            return best
        best = improved
    return best


def _same_basin(z: list, other: list) -> bool:
    """Whether both phases' ratios are back within a hop of other's."""
    return abs(z[2] - other[2]) < 0.02 and abs(z[4] - other[4]) < 0.02


def fastest(problem, starts: tuple) -> tuple[Shape, float]:
    """The least duration (1) within every limit: Newton's method from each start, then
    ratio hops from the best; its shape and duration."""
    best = min((local(problem, start(problem, shape)) for shape in starts),
               key=lambda found: found.duration)
    best = hopped(problem, best)
    u, x_a, r_a, x_d, r_d = best.z
    t3 = best.duration
    return Shape(math.exp(x_a) / t3, math.exp(x_d) / t3, r_a, r_d), t3


def branch_curvatures(terms, q: float, r: float) -> list:
    """The branches of branch_gradients with second derivatives: per branch (kind, |e|,
    m_q, m_r, m_qq, m_qr, m_rr), kind 0 and 1 for the ends, 2 and 3 for the largest inner
    extremum where e > 0 and where e < 0 (phase_limits.branch_curvature: an inner branch's
    second derivatives carry the argmax's motion)."""
    (e0, e1, e2, e3, e4), _, _ = peak_polynomials(terms, q, r)
    tiny = 1e-12 * max(abs(e0), abs(e1), abs(e2), abs(e3), abs(e4))
    found = {}
    for s in (0.0, 1.0, *inner_extrema(terms, q, r)):
        value = e0 + s * (e1 + s * (e2 + s * (e3 + s * e4)))
        if abs(value) <= tiny:
            continue
        if s <= MERGED_GAP:
            kind = 0
        elif s >= 1.0 - MERGED_GAP:
            kind = 1
        else:
            kind = 2 if value > 0.0 else 3
        if kind in found and found[kind][1] >= abs(value):
            continue
        found[kind] = (kind, *branch_curvature(terms, q, r, s))
    return list(found.values())


def _bench_family():
    """bench/bench_family.py's random cases (its generator), loaded from beside this
    directory."""
    path = Path(__file__).resolve().parent.parent / 'bench_family.py'
    spec = importlib.util.spec_from_file_location('bench_family', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seeds', default='1,2')
    parser.add_argument('--cases', type=int, default=40)
    parser.add_argument('--no-hops', action='store_true', help='the starts alone')
    args = parser.parse_args()
    global HOP_ROUNDS
    HOP_ROUNDS = 0 if args.no_hops else HOP_ROUNDS
    motor = MotorParameters()
    for name, limits in (('Table I', Limits.table_one()),
                         ('9 V, 1.27 N m', Limits(voltage=9.0, torque=1.27))):
        problem = physical.problem(math.radians(120.0), limits, motor)
        started = time.perf_counter()
        for _ in range(10):
            _, newton = fastest(problem, optimal.MIN_TIME_STARTS[:2])
        mine = (time.perf_counter() - started) / 10
        started = time.perf_counter()
        for _ in range(10):
            _, product = physical.fastest(problem, optimal.MIN_TIME_STARTS)
        theirs = (time.perf_counter() - started) / 10
        print(f'{name}: Newton {newton:.12f} s in {mine * 1e3:.2f} ms, the product\'s '
              f'search {product:.12f} s in {theirs * 1e3:.2f} ms')
    generator = _bench_family()
    worse, better, count = [], [], 0
    for seed in (int(s) for s in args.seeds.split(',')):
        rng = np.random.default_rng(seed)
        for index in range(args.cases):
            move, limits = generator.random_case(rng)
            problem = physical.problem(move, limits, motor)
            starts = optimal.MIN_TIME_STARTS + \
                (optimal.JERK_LIMITED_SHAPE,) * (limits.jerk is not None)
            product = physical.fastest(problem, starts)[1]
            newton = fastest(problem, optimal.MIN_TIME_STARTS[:2])[1]
            count += 1
            if newton > product * (1 + 1e-9):
                worse.append((seed, index, newton / product - 1))
            elif newton < product * (1 - 1e-8):
                better.append((seed, index, newton / product - 1))
    print(f'{count} random cases: Newton longer than the product by > 1e-9 in {len(worse)}, '
          f'shorter by > 1e-8 in {len(better)}')
    for seed, index, gap in worse + better:
        print(f'    seed {seed} case {index}: {gap:+.2e}')


if __name__ == '__main__':
    main()
