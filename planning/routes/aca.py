"""Algorithm 3: global trajectory by the ant colony algorithm (ant-cycle, m = n ants).

The pseudo-code is inconsistent in places; this is the reading implemented:

- dis(u, k) is the centre-to-centre distance of adjacent empty cells (l, or l*sqrt(2) for a
  diagonal neighbour) and infinite otherwise, so eta = 1/dis only exists on edges of G.
- Ant j starts on vertex j (line 2). At each step it takes u = the latest vertex of its tabu list
  that still has unvisited neighbours (lines 13-18). A vertex without unvisited neighbours never
  gets one back, so u is the top of a depth-first stack and the ant flies back to u through its
  parents: those moves are its backtracks.
- The next vertex is the most probable one (line 26), p ~ eta^alpha * tau^beta over the
  unvisited neighbours of u: a deterministic argmax, no roulette wheel; on equal weights the
  lowest cell id wins.
- len(ant) is the length in metres of its flown walk, backtracks included (what lines 30-46 try
  to add up), computed as l * (straight moves + sqrt(2) * diagonal moves) so that walks of equal
  length compare equal exactly.
- Every ant deposits (the pseudo-code's lines 61-66 loop over all ants; the prose says the
  shortest path updates) Q / len on the edges it chose, parent -> child for each vertex it visited
  (lines 61-66, with the tabu pairs that a backtrack separates replaced by the real edge), in both
  directions since G is undirected. Delta-tau is reset to 0 every iteration (the pseudo-code
  initialises it to 1 and never resets it, which would let old tours dominate for ever); then
  tau = rho * tau + delta-tau (line 69, rho is the persistence).
- The result is the shortest flown walk of any ant over all iter_max iterations (lines 47-60
  pick the shortest of an iteration; keeping the best across iterations loses nothing); ties go
  to the earlier iteration, then to the lower start cell id. With `start` given, only the walks
  of the ant that starts there count.
- Pheromone sums run over the ants in vertex order, so the result is reproducible to the bit.

The ants fly in lockstep, one move (forward or backtrack) per step for all of them at once, with
per-ant stacks in numpy arrays: m = n makes a Python loop over ants and steps far too slow.
Time and memory grow as n^2, so graphs above MAX_VERTICES are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planning.graph import ConnectivityGraph
from planning.routes.walk import check_start, disconnected

SQRT2 = math.sqrt(2.0)
MAX_VERTICES = 4000


@dataclass(frozen=True)
class _Padded:
    """The graph as fixed-width rows: neighbour vertex and CSR slot per (vertex, position)."""

    nbr: np.ndarray  # (n, D) neighbour vertex, n (a sentinel that is always visited) as padding
    slot: np.ndarray  # (n, D) CSR edge slot, E as padding
    src: np.ndarray  # (E,) source vertex of each slot
    rev: np.ndarray  # (E,) slot of the reverse edge
    diagonal: np.ndarray  # (E + 1,) whether a slot joins diagonal neighbours
    rows: np.ndarray  # (n,) grid row of each vertex
    cols: np.ndarray  # (n,) grid column of each vertex


def _pad(graph: ConnectivityGraph) -> _Padded:
    n, e = graph.n, len(graph.indices)
    deg = graph.degree
    src = np.repeat(np.arange(n), deg)
    pos = np.arange(e) - graph.indptr[src]
    width = max(int(deg.max()), 1)
    nbr = np.full((n, width), n, dtype=np.int64)
    slot = np.full((n, width), e, dtype=np.int64)
    nbr[src, pos] = graph.indices
    slot[src, pos] = np.arange(e)
    # CSR is sorted by (src, dst); sorting the slots by (dst, src) lists each slot's reverse.
    rev = np.lexsort((src, graph.indices))
    rows, cols = graph.grid.rows_cols(graph.cells)
    diagonal = np.append(
        (rows[src] != rows[graph.indices]) & (cols[src] != cols[graph.indices]), False
    )
    return _Padded(nbr, slot, src, rev, diagonal, rows, cols)


def _fly(pad: _Padded, weight: np.ndarray, l: float) -> tuple[np.ndarray, np.ndarray]:
    """One iteration: every ant's flown length and the slots of its n-1 forward moves, in order.

    tau is fixed during an iteration, so each vertex ranks its neighbours once (weight down, cell
    id up) and "the most probable unvisited neighbour" is the first unvisited one in that order.
    """
    n = len(pad.nbr)
    order = np.lexsort(
        (
            np.broadcast_to(np.arange(pad.slot.shape[1]), pad.slot.shape),
            -np.append(weight, -np.inf)[pad.slot],
        ),
        axis=-1,
    )
    nbr = np.take_along_axis(pad.nbr, order, axis=1)
    slot = np.take_along_axis(pad.slot, order, axis=1)
    ants = np.arange(n)
    stack = np.zeros((n, n), dtype=np.int64)
    stack[:, 0] = ants
    top = ants.copy()
    depth = np.zeros(n, dtype=np.int64)
    seen = np.zeros((n, n + 1), dtype=bool)
    seen[:, n] = True
    seen[ants, ants] = True
    seen_flat = seen.reshape(-1)
    chosen = np.zeros((n, n - 1), dtype=np.int64)
    count = np.ones(n, dtype=np.int64)
    moves = np.zeros(n, dtype=np.int64)
    diagonals = np.zeros(n, dtype=np.int64)
    active = ants
    while active.size:
        here = top[active]
        free = ~seen_flat[(active * (n + 1))[:, None] + nbr[here]]
        j = free.argmax(axis=1)
        fwd = free[np.arange(len(active)), j]
        a, ja, ha = active[fwd], j[fwd], here[fwd]
        if a.size:
            v, s = nbr[ha, ja], slot[ha, ja]
            depth[a] += 1
            stack[a, depth[a]] = v
            top[a] = v
            seen_flat[a * (n + 1) + v] = True
            chosen[a, count[a] - 1] = s
            count[a] += 1
            diagonals[a] += pad.diagonal[s]
        b = active[~fwd]
        if b.size:
            if np.any(depth[b] == 0):
                raise disconnected(n, int(count[b].min()))
            depth[b] -= 1
            hb, top[b] = here[~fwd], stack[b, depth[b]]
            diagonals[b] += (pad.rows[hb] != pad.rows[top[b]]) & (pad.cols[hb] != pad.cols[top[b]])
        moves[active] += 1
        active = active[count[active] < n]
    return l * ((moves - diagonals) + SQRT2 * diagonals), chosen


def _replay(start: int, slots: np.ndarray, pad: _Padded, graph: ConnectivityGraph) -> np.ndarray:
    """The flown walk of an ant from its forward moves: back up the stack to each move's source."""
    stack, walk = [start], [start]
    for s in slots.tolist():
        u = int(pad.src[s])
        while stack[-1] != u:
            stack.pop()
            walk.append(stack[-1])
        v = int(graph.indices[s])
        stack.append(v)
        walk.append(v)
    return np.array(walk, dtype=np.int64)


def plan(
    graph: ConnectivityGraph,
    start: int | None = None,
    *,
    alpha: float = 0.5,
    beta: float = 1.0,
    rho: float = 0.9,
    Q: float = 2.0,
    iter_max: int = 20,
) -> np.ndarray:
    """Flown walk of Algorithm 3; the defaults are the paper's parameters (Section IV.A)."""
    first = check_start(graph, start, 0)
    n = graph.n
    if n > MAX_VERTICES:
        raise ValueError(
            f"{n} empty cells are too many for the ant colony (m = n ants: time and memory grow "
            f"as n^2; limit {MAX_VERTICES}): use the greedy planner or larger cells"
        )
    if iter_max < 1:
        raise ValueError(f"parameter iter_max={iter_max} must be >= 1")
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"parameter rho={rho:g} (the pheromone persistence) must be in [0, 1]")
    if Q < 0:
        raise ValueError(f"parameter Q={Q:g} (the pheromone deposit) must be >= 0")
    if n == 1:
        return np.array([first], dtype=np.int64)
    pad = _pad(graph)
    dist = graph.weights
    eta_alpha = (1.0 / dist) ** alpha
    tau = np.ones(len(dist))
    best_length, best_ant, best_slots = np.inf, first, np.zeros(0, dtype=np.int64)
    for _ in range(iter_max):
        length, chosen = _fly(pad, eta_alpha * tau**beta, graph.grid.cell_size)
        ant = int(np.argmin(length)) if start is None else first
        if length[ant] < best_length:
            best_length, best_ant, best_slots = length[ant], ant, chosen[ant].copy()
        deposit = np.bincount(
            chosen.ravel(), weights=np.repeat(Q / length, n - 1), minlength=len(dist)
        )
        tau = rho * tau + (deposit + deposit[pad.rev])  # bracketed: tau stays symmetric
    return _replay(best_ant, best_slots, pad, graph)
