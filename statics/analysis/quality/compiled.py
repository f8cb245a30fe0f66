"""Compiled expanding-polytope search for the L1 Ferrari-Canny epsilon (numba).

The search of :mod:`statics.analysis.quality.search` (its module docstring) for one
wrench set ``conv(P)``, P (g, 6) the primitive wrenches of a grasp with torques scaled:
epsilon is the radius of the largest ball centred at the origin inside ``conv(P)``
(Ferrari and Canny, 1992), positive exactly when the grasp is in force closure, i.e.
when the primitive wrenches positively span R^6 (Murray, Li and Sastry, 1994, ch. 5).
Here the hull of the vertices S found so far is kept by the beneath-beyond method
(Preparata and Shamos, 1985, ch. 3) in compiled code, instead of qhull, whose per-call
overhead dominates the small hulls of this search. Imported only on the first search
(:mod:`statics.analysis.quality.epsilon`): ``import statics`` does not import numba.

The hull is simplicial. A facet is 6 vertices (positions in S, ascending), a unit
outward normal n and an offset o (``n . x <= o`` inside); normals are oriented by an
interior point c, the centroid of the first simplex. A point x beyond some facet
(``n . x - o > tol``) joins S: the facets it sees are replaced by the cones from x over
the horizon, the ridges of exactly one seen facet (ridges are matched by their 5 vertex
positions in a hash table). Every facet's hyperplane passes through its vertices and
has S below it (within ``accept``), and the facets form a closed surface around c, so
they cover the boundary of ``conv(S)``: their smallest offset bounds epsilon from below (``conv(S)``
is inside ``conv(P)``), and ``h(n) = max_j n . P_j`` bounds it from above for every unit
n. The search stops where qhull's does.

Where floating point makes the hull doubtful, the search returns FAILED and the caller
runs qhull's search instead: a new facet that is degenerate (a diagonal entry of its
edge matrix's R factor <= DEGENERATE times the largest before it) or without c more
than ``tol`` inside, a point of S more than ``accept`` above a new facet, a ridge of
more than two seen facets, a support point found before while the bounds have not
met, a start without 7 affinely independent points (heights > ``accept``), or S of
MAX_VERTICES points. The surface stays closed: where the new facets do not meet in
exactly two on every ridge through x (a pinched horizon), the search fails too
(:func:`cones_paired`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Outcomes of :func:`search`.
OK, NOT_INTERIOR, FAILED = 0, 1, 2
#: A ridge is keyed by its 5 vertex positions in S, KEY_BITS bits each (60 of 64).
KEY_BITS = 12
#: Most points S may hold (positions must fit in KEY_BITS).
MAX_VERTICES = 1 << KEY_BITS
#: A facet is degenerate where a diagonal entry of its edge matrix's R factor is at or
#: below this times the largest before it.
DEGENERATE = 1e-14
#: Facets allocated for a new hull; the storage doubles when it fills.
INITIAL_FACETS = 512

#: Facet storage (rows are facets): vertices (positions in S, ascending), unit outward
#: normals, offsets, support heights along the normals (NaN until computed) and the
#: support points' indices into P.
Hull = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@njit(cache=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` of two 6-vectors."""
    total = 0.0
    for i in range(6):
        total += a[i] * b[i]
    return total


@njit(cache=True)
def _support(points: np.ndarray, normal: np.ndarray) -> tuple[int, float]:
    """Index and value of ``max_j points[j] . normal`` over the rows of ``points``."""
    best, height = 0, -np.inf
    for j in range(len(points)):
        value = _dot(points[j], normal)
        if value > height:
            best, height = j, value
    return best, height


@njit(cache=True)
def _plane(
    S: np.ndarray, vertices: np.ndarray, interior: np.ndarray, tol: float, normal: np.ndarray
) -> tuple[float, bool]:
    """Unit normal n (written into ``normal``, 6) and offset o of the hyperplane through
    the points ``S[vertices]`` (6), with ``interior`` below it.

    n spans the null space of the 5 x 6 edge matrix ``E_i = S[v_i] - S[v_0]``: with the
    Householder QR factorisation ``E^T = Q R`` (Q orthogonal, 6 x 6), ``n = Q e_6``.
    Returns (o, ok); not ok when degenerate or when ``interior`` is not more than ``tol``
    below.
    """
    E = np.empty((5, 6))  # rows: the edges, reflected in turn
    for i in range(5):
        for c in range(6):
            E[i, c] = S[vertices[i + 1], c] - S[vertices[0], c]
    V = np.zeros((5, 6))  # the reflectors H_k = I - beta_k v_k v_k^T
    beta = np.empty(5)
    largest = 0.0
    for k in range(5):
        sigma = 0.0
        for c in range(k, 6):
            sigma += E[k, c] * E[k, c]
            V[k, c] = E[k, c]
        alpha = -np.sqrt(sigma) if E[k, k] > 0.0 else np.sqrt(sigma)  # R_kk
        largest = max(largest, abs(alpha))
        if abs(alpha) <= DEGENERATE * largest:
            return 0.0, False
        V[k, k] -= alpha
        beta[k] = 1.0 / (sigma - alpha * E[k, k])
        for j in range(k + 1, 5):
            s = beta[k] * _dot(V[k], E[j])
            for c in range(k, 6):
                E[j, c] -= s * V[k, c]
    for c in range(6):
        normal[c] = 1.0 if c == 5 else 0.0
    for k in range(4, -1, -1):
        s = beta[k] * _dot(V[k], normal)
        for c in range(k, 6):
            normal[c] -= s * V[k, c]
    offset = _dot(normal, S[vertices[0]])
    depth = offset - _dot(normal, interior)
    if depth < 0.0:
        for c in range(6):
            normal[c] = -normal[c]
        offset, depth = -offset, -depth
    return offset, depth > tol


@njit(cache=True)
def _first_simplex(P: np.ndarray, start: np.ndarray, height: float) -> tuple[np.ndarray, bool]:
    """7 affinely independent points of ``P[start]``, picked greedily: each one the
    farthest from the affine hull of those before (Gram-Schmidt). Returns their
    indices into P and whether every such distance exceeds ``height``."""
    chosen = np.empty(7, np.int64)
    chosen[0] = start[0]
    basis = np.zeros((6, 6))  # orthonormal rows: the directions of the affine hull
    residual = np.empty((len(start), 6))  # of P[start] - P[chosen[0]], off the basis
    for m in range(len(start)):
        for c in range(6):
            residual[m, c] = P[start[m], c] - P[chosen[0], c]
    for step in range(6):
        farthest, pick = 0.0, 0
        for m in range(len(start)):
            distance = np.sqrt(_dot(residual[m], residual[m]))
            if distance > farthest:
                farthest, pick = distance, m
        if farthest <= height:
            return chosen, False
        chosen[step + 1] = start[pick]
        for c in range(6):
            basis[step, c] = residual[pick, c] / farthest
        for m in range(len(start)):
            projection = _dot(basis[step], residual[m])
            for c in range(6):
                residual[m, c] -= projection * basis[step, c]
    return chosen, True


@njit(cache=True)
def _new_hull(capacity: int) -> Hull:
    """Empty facet storage for ``capacity`` facets."""
    return (
        np.empty((capacity, 6), np.int64),
        np.empty((capacity, 6)),
        np.empty(capacity),
        np.empty(capacity),
        np.empty(capacity, np.int64),
    )


@njit(cache=True)
def _move(source: Hull, f: int, target: Hull, t: int) -> None:
    """Copy facet f of ``source`` into place t of ``target``."""
    for c in range(6):
        target[0][t, c] = source[0][f, c]
        target[1][t, c] = source[1][f, c]
    target[2][t] = source[2][f]
    target[3][t] = source[3][f]
    target[4][t] = source[4][f]


@njit(cache=True)
def _grown(hull: Hull, nf: int, rows: int) -> Hull:
    """The nf facets of ``hull`` in new storage for ``rows`` facets."""
    grown = _new_hull(rows)
    for f in range(nf):
        _move(hull, f, grown, f)
    return grown


@njit(cache=True, inline="always")
def _ridge_key(vertices: np.ndarray, f: int, omitted: int) -> int:
    """The key of the ridge of facet f without its vertex at ``omitted``: the other 5
    positions, KEY_BITS bits each."""
    key = 0
    for i in range(6):
        if i != omitted:
            key = (key << KEY_BITS) | vertices[f, i]
    return key


@njit(cache=True, inline="always")
def _slot(table: np.ndarray, key: int) -> int:
    """The slot of ``key`` in the open-addressing ``table`` (-1 for an empty slot; its
    size a power of two): where it is, or the empty slot where it goes."""
    mask = len(table) - 1
    h = (key ^ (key >> 17) ^ (key >> 31) ^ (key >> 43)) & mask
    while table[h] != -1 and table[h] != key:
        h = (h + 1) & mask
    return h


@njit(cache=True)
def cones_paired(cones: np.ndarray, nc: int) -> bool:
    """Whether the ``nc`` new facets ``cones`` (a horizon ridge each, then x) meet in
    exactly two on each of their ridges through x.

    Then the surface stays closed: the ridges of unseen facets are unchanged, a ridge
    of two seen facets goes with them, and a horizon ridge (of one seen facet) passes
    from that facet to its cone. A pinched horizon (seen facets meeting at a lower face
    only) gives a ridge through x of four cones. The 5 nc ridges counted are all paired
    exactly when none is counted thrice and there are 5 nc / 2 distinct ones."""
    size = 16
    while size < 10 * nc:
        size *= 2
    table = np.full(size, -1, np.int64)
    count = np.zeros(size, np.int64)
    distinct = 0
    for e in range(5 * nc):
        key = _ridge_key(cones, e // 5, e % 5)
        h = _slot(table, key)
        if table[h] == -1:
            table[h] = key
            distinct += 1
        count[h] += 1
        if count[h] > 2:
            return False
    return 2 * distinct == 5 * nc


@njit(cache=True)
def _insert(
    S: np.ndarray,
    ns: int,
    x: np.ndarray,
    hull: Hull,
    nf: int,
    interior: np.ndarray,
    tol: float,
    accept: float,
) -> tuple[bool, int, int, Hull]:
    """Add the point x (6) to S (ns points) and its hull (nf facets), beneath-beyond.

    Returns (ok, ns, nf, hull): the storage may have grown; x not beyond any facet by
    more than ``tol`` changes nothing."""
    vertices, normals, offsets = hull[0], hull[1], hull[2]
    seen = np.empty(nf, np.int64)
    nv = 0
    for f in range(nf):
        if _dot(normals[f], x) - offsets[f] > tol:
            seen[nv] = f
            nv += 1
    if nv == 0:
        return True, ns, nf, hull
    if ns == MAX_VERTICES:
        return False, ns, nf, hull
    for c in range(6):
        S[ns, c] = x[c]
    p = ns
    ns += 1
    size = 16
    while size < 12 * nv:
        size *= 2
    table = np.empty(size, np.int64)  # ridge keys by open addressing, -1 for none
    owner = np.empty(size, np.int64)  # the first (seen facet, omitted vertex) of each
    count = np.zeros(size, np.int64)
    for h in range(size):
        table[h] = -1
    for e in range(6 * nv):
        key = _ridge_key(vertices, seen[e // 6], e % 6)
        h = _slot(table, key)
        if table[h] == -1:
            table[h], owner[h] = key, e
        count[h] += 1
    cones = _new_hull(6 * nv)
    nc = 0
    for h in range(size):
        if count[h] > 2:
            return False, ns, nf, hull
        if count[h] == 1:  # a horizon ridge: the cone from x over it
            f, omitted = seen[owner[h] // 6], owner[h] % 6
            c = 0
            for i in range(6):
                if i != omitted:
                    cones[0][nc, c] = vertices[f, i]
                    c += 1
            cones[0][nc, 5] = p
            offset, ok = _plane(S, cones[0][nc], interior, tol, cones[1][nc])
            if not ok or _support(S[:ns], cones[1][nc])[1] - offset > accept:
                return False, ns, nf, hull
            cones[2][nc] = offset
            cones[3][nc] = np.nan
            nc += 1
    if not cones_paired(cones[0], nc):
        return False, ns, nf, hull
    if nf - nv + nc > len(offsets):
        hull = _grown(hull, nf, 2 * (nf - nv + nc))
    for c in range(nc):  # into the seen facets' places first, then appended
        _move(cones, c, hull, seen[c] if c < nv else nf + c - nv)
    nf += max(0, nc - nv)
    for s in range(nv - 1, nc - 1, -1):  # seen facets left over: the last facets move in
        nf -= 1
        if seen[s] != nf:
            _move(hull, nf, hull, seen[s])
    return True, ns, nf, hull


@njit(cache=True)
def _bounds(
    P: np.ndarray,
    hull: Hull,
    nf: int,
    batch: int,
    tol: float,
    found: np.ndarray,
    new: np.ndarray,
) -> tuple[float, float, int]:
    """Lower and upper bounds on epsilon (module docstring), and the support points
    (indices into P, not yet ``found``) along the normals of the ``batch`` facets closest
    to the origin that they lie beyond by more than ``tol``, written into ``new``.
    Returns (lower, upper, number of new points)."""
    _, normals, offsets, heights, support = hull
    count = min(batch, nf)
    closest = np.empty(count, np.int64)  # the smallest offsets, ascending
    size = 0
    for f in range(nf):
        if size == count and offsets[f] >= offsets[closest[size - 1]]:
            continue
        i = min(size, count - 1)
        while i > 0 and offsets[closest[i - 1]] > offsets[f]:
            closest[i] = closest[i - 1]
            i -= 1
        closest[i] = f
        size = min(size + 1, count)
    upper = np.inf
    for t in range(count + nf):  # the closest facets first, then any that can lower upper
        f = closest[t] if t < count else t - count
        if offsets[f] >= upper and t >= count:
            continue
        if np.isnan(heights[f]):
            support[f], heights[f] = _support(P, normals[f])
        upper = min(upper, heights[f])
    added = 0
    for t in range(count):
        f = closest[t]
        fresh = heights[f] - offsets[f] > tol and not found[support[f]]
        for m in range(added):
            fresh = fresh and new[m] != support[f]
        if fresh:
            new[added] = support[f]
            added += 1
    return offsets[closest[0]], upper, added


@njit(cache=True)
def search(
    P: np.ndarray,
    start: np.ndarray,
    batch: int,
    epsilon_tolerance: float,
    hull_tolerance: float,
) -> tuple[float, int, int]:
    """Epsilon of ``conv(P)`` (g, 6) by the expanding-polytope search from the points
    ``P[start]``, adding the support points along the normals of the ``batch`` facets
    closest to the origin per step.

    With ``s = max(1, max |P|)``: bounds within ``tol = 1e-12 s`` of each other have
    met, and a point is beyond a facet by more than tol; a point of S up to
    ``accept = hull_tolerance s`` above a facet is accepted; an epsilon or upper bound
    <= ``epsilon_tolerance`` [N] means NOT_INTERIOR.

    Returns (epsilon, status, facets): status OK, NOT_INTERIOR (epsilon 0) or FAILED
    (module docstring; epsilon 0); facets of the last hull.
    """
    scale = 1.0
    for j in range(len(P)):
        for c in range(6):
            scale = max(scale, abs(P[j, c]))
    tol, accept = 1e-12 * scale, hull_tolerance * scale
    simplex, ok = _first_simplex(P, start, accept)
    if not ok:
        return 0.0, FAILED, 0
    S = np.empty((len(P), 6))
    found = np.zeros(len(P), np.bool_)
    interior = np.zeros(6)  # the centroid of the first simplex
    for i in range(7):
        found[simplex[i]] = True
        for c in range(6):
            S[i, c] = P[simplex[i], c]
            interior[c] += S[i, c] / 7.0
    ns = nf = len(simplex)  # (not literals: one compiled _insert and _bounds)
    hull = _new_hull(INITIAL_FACETS)
    for f in range(7):  # the facet without vertex f
        for i in range(6):
            hull[0][f, i] = i if i < f else i + 1
        hull[2][f], ok = _plane(S, hull[0][f], interior, tol, hull[1][f])
        hull[3][f] = np.nan
        if not ok:
            return 0.0, FAILED, 0
    for j in start:
        if not found[j]:
            found[j] = True
            ok, ns, nf, hull = _insert(S, ns, P[j], hull, nf, interior, tol, accept)
            if not ok:
                return 0.0, FAILED, nf
    new = np.empty(batch, np.int64)
    while True:
        lower, upper, added = _bounds(P, hull, nf, batch, tol, found, new)
        if upper <= epsilon_tolerance or upper - lower <= tol:
            break
        if added == 0:  # a point found before is beyond a closest facet: doubtful
            return 0.0, FAILED, nf
        for m in range(added):
            found[new[m]] = True
            ok, ns, nf, hull = _insert(S, ns, P[new[m]], hull, nf, interior, tol, accept)
            if not ok:
                return 0.0, FAILED, nf
    epsilon = min(lower, upper)
    if epsilon <= epsilon_tolerance:
        return 0.0, NOT_INTERIOR, nf
    return epsilon, OK, nf


@njit(cache=True)
def search_many(
    points: np.ndarray,
    starts: np.ndarray,
    batch: int,
    epsilon_tolerance: float,
    hull_tolerance: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`search` of each point set ``points[n]`` (n, g, 6) from ``starts[n]`` (n, m):
    epsilons (n,), statuses (n,), facets (n,)."""
    n = len(points)
    epsilon = np.zeros(n)
    status = np.empty(n, np.int64)
    facets = np.empty(n, np.int64)
    for i in range(n):
        epsilon[i], status[i], facets[i] = search(
            points[i], starts[i], batch, epsilon_tolerance, hull_tolerance
        )
    return epsilon, status, facets
