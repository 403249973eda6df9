"""Path planning shared by the A* robot and the greedy agent.

:class:`Kitchen` holds one layout's tables, built once and cached per layout
(:func:`kitchen`): all-pairs shortest path lengths in cells between walkable cells (a BFS per
cell), the cells and facings from which each appliance or counter can be interacted with, the
articulation cells of the floor, and a cache of A* paths per ``(start, target, blocked)``.
Nearest-target queries are table lookups; paths, action sequences (:meth:`Kitchen.actions`)
and exact distances around teammates come from the cached A*.

:class:`World` is the small world view both agents plan on: where loose objects lie, what is
in each pot, what each agent holds. It is built from the true state
(:func:`world_from_state`) or from a belief (:func:`world_from_belief`), so every decision rule
works the same on either.

:class:`Mover` turns "interact with target T" into one action per decision, with the teammate
as an obstacle and a bounded wait-then-detour rule that keeps two agents from deadlocking in a
corridor: when no path exists around the teammate it waits ``patience`` decisions, then one of
the two steps aside into a refuge (a cell whose removal leaves the floor connected) and waits
there until its way is free.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple
from weakref import WeakKeyDictionary

import networkx as nx
import numpy as np

from overcooked_po.belief.belief import Belief
from overcooked_po.core.layout import Layout, recipe
from overcooked_po.core.rules import INTERACT, STAY
from overcooked_po.core.state import ORIENTATIONS, GameState, Pos
from overcooked_po.visibility import Observation

#: Distance (cells) standing for "unreachable".
INF = 1 << 20


def astar(
    walkable: Collection[Pos],
    start: Pos,
    goals: Collection[Pos],
    blocked: Collection[Pos] = (),
) -> list[Pos] | None:
    """A shortest 4-connected path of cells from ``start`` to the nearest of ``goals``.

    A* with path cost 1 per step and the Manhattan distance to the nearest goal as the
    (admissible) heuristic. Cells in ``blocked`` cannot be entered (the start itself may be
    blocked). Returns the cells from ``start`` to the reached goal, both included
    (``[start]`` when the start is a goal), or None when no goal can be reached.
    """
    goal_set = {g for g in goals if g in walkable and g not in blocked}
    if start in goal_set:
        return [start]
    if not goal_set:
        return None
    goal_list = tuple(goal_set)

    def h(p: Pos) -> int:
        return min(abs(p[0] - g[0]) + abs(p[1] - g[1]) for g in goal_list)

    cost = {start: 0}
    parent: dict[Pos, Pos] = {}
    heap = [(h(start), 0, start)]
    while heap:
        _, neg_g, p = heapq.heappop(heap)
        g = -neg_g
        if g > cost[p]:
            continue
        if p in goal_set:
            path = [p]
            while p != start:
                p = parent[p]
                path.append(p)
            path.reverse()
            return path
        x, y = p
        for q in ((x, y - 1), (x, y + 1), (x + 1, y), (x - 1, y)):
            if q not in walkable or q in blocked:
                continue
            ng = g + 1
            if ng < cost.get(q, INF):
                cost[q] = ng
                parent[q] = p
                heapq.heappush(heap, (ng + h(q), -ng, q))
    return None


#: Most entries the distance rows of one kitchen keep (about 100 bytes each).
_DIST_ENTRIES = 1 << 20


class _Rows(dict):
    """Rows ``start -> {cell: distance}`` computed on first use; the oldest dropped above
    ``size`` rows (at least 16)."""

    def __init__(self, compute: Any, size: int) -> None:
        super().__init__()
        self._compute, self._size = compute, max(16, size)

    def __missing__(self, start: Pos) -> dict[Pos, int]:
        if len(self) >= self._size:
            self.pop(next(iter(self)), None)
        row = self[start] = self._compute(start)
        return row


class Kitchen:
    """Planning tables of one layout (all distances in cells, one cell per move)."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout
        floor = layout.floor
        self.floor = floor
        #: (action, neighbour cell) pairs of each floor cell.
        self.neighbors: dict[Pos, tuple[tuple[int, Pos], ...]] = {}
        for p in floor:
            self.neighbors[p] = tuple(
                (a, q)
                for a, (dx, dy) in enumerate(ORIENTATIONS)
                if (q := (p[0] + dx, p[1] + dy)) in floor
            )
        #: The move action from a floor cell to a neighbouring one.
        self.move_action = {(p, q): a for p in floor for a, q in self.neighbors[p]}
        #: ``dist[a][b]``: shortest path length in cells, for the reachable cells only. On
        #: large kitchens a row is computed when first used and the oldest rows are dropped.
        self.dist: dict[Pos, dict[Pos, int]] = _Rows(self._bfs, _DIST_ENTRIES // len(floor))
        if len(floor) ** 2 <= _DIST_ENTRIES:
            for p in floor:
                self.dist[p] = self._bfs(p)
        access: dict[Pos, list[tuple[Pos, int]]] = {}
        for p in sorted(floor):
            for a, (dx, dy) in enumerate(ORIENTATIONS):
                t = (p[0] + dx, p[1] + dy)
                if t not in floor:
                    access.setdefault(t, []).append((p, a))
        #: For each non-floor cell next to the floor: (cell, facing action) pairs to use it from.
        self.access: dict[Pos, tuple[tuple[Pos, int], ...]] = {
            t: tuple(v) for t, v in access.items()
        }
        #: The facing action that makes an agent on ``cell`` face ``target``.
        self.face: dict[tuple[Pos, Pos], int] = {
            (c, t): a for t, v in self.access.items() for c, a in v
        }
        graph = nx.Graph()
        graph.add_nodes_from(floor)
        graph.add_edges_from((p, q) for p in floor for _, q in self.neighbors[p])
        #: Floor cells whose removal disconnects the floor (corridor cells).
        self.articulation = frozenset(nx.articulation_points(graph))
        self.component = {
            p: i for i, comp in enumerate(nx.connected_components(graph)) for p in comp
        }
        #: Components (ids) from which each target can be used.
        self.target_components: dict[Pos, frozenset[int]] = {
            t: frozenset(self.component[c] for c, _ in v) for t, v in self.access.items()
        }
        #: True when the floor falls apart into several regions (items must be handed over).
        self.split = len(set(self.component.values())) > 1
        self.counters = tuple(p for p in layout.counter_positions if p in self.access)
        self.pot_set = frozenset(layout.pot_positions)
        self.sources: dict[str, tuple[Pos, ...]] = {
            kind: tuple(p for p, k in layout.dispensers.items() if k == kind and p in self.access)
            for kind in ("onion", "tomato", "dish")
        }
        busy = set(layout.pot_positions) | set(layout.serving_positions) | set(layout.dispensers)
        score = {
            p: sum(1 for _, q in self._around(p) if q in busy) + 10 * (p in self.articulation)
            for p in floor
        }
        low = min(score.values())
        #: Floor cells out of the way (fewest appliances in reach, no corridor cells if
        #: possible), where an agent with nothing to do waits.
        self.parking = frozenset(p for p, v in score.items() if v == low)
        #: Counters and pots that can be looked at from the floor (for exploring).
        self.watch = self.counters + tuple(p for p in layout.pot_positions if p in self.access)
        self._paths: dict[tuple[Pos, Pos, frozenset[Pos]], tuple[Pos, ...] | None] = {}
        self._refuges: dict[tuple[Pos, frozenset[Pos]], tuple[Pos, int] | None] = {}
        self._between: dict[tuple[Pos, Pos], int] = {}
        self._useful: dict[tuple[str, ...], tuple[str, ...]] = {}

    @staticmethod
    def _around(p: Pos) -> tuple[tuple[int, Pos], ...]:
        return tuple((a, (p[0] + dx, p[1] + dy)) for a, (dx, dy) in enumerate(ORIENTATIONS))

    def _bfs(self, start: Pos) -> dict[Pos, int]:
        dist = {start: 0}
        queue = deque([start])
        while queue:
            p = queue.popleft()
            d = dist[p] + 1
            for _, q in self.neighbors[p]:
                if q not in dist:
                    dist[q] = d
                    queue.append(q)
        return dist

    # -- distances --------------------------------------------------------------------------
    def distance(self, a: Pos, b: Pos) -> int:
        """Shortest path length in cells between two floor cells (:data:`INF` if none)."""
        return self.dist[a].get(b, INF)

    def target_distance(self, pos: Pos, target: Pos, blocked: Collection[Pos] = ()) -> int:
        """Cells to walk from ``pos`` to a cell that can use ``target``, ignoring teammates
        except that access cells in ``blocked`` do not count (:data:`INF` if none)."""
        row = self.dist[pos]
        best = INF
        for c, _ in self.access.get(target, ()):
            if c not in blocked:
                d = row.get(c, INF)
                if d < best:
                    best = d
        return best

    def between(self, a: Pos, b: Pos) -> int:
        """Cells to walk from a cell using target ``a`` to one using target ``b`` (cached)."""
        key = (a, b)
        d = self._between.get(key)
        if d is None:
            d = min(
                (self.target_distance(c, b) for c, _ in self.access.get(a, ())), default=INF
            )
            self._between[key] = d
        return d

    def nearest(
        self, pos: Pos, targets: Iterable[Pos], blocked: Collection[Pos] = ()
    ) -> tuple[Pos | None, int]:
        """The target nearest to ``pos`` by path length and its distance in cells
        (``(None, INF)`` when none can be reached)."""
        best, best_d = None, INF
        for t in targets:
            d = self.target_distance(pos, t, blocked)
            if d < best_d:
                best, best_d = t, d
        return best, best_d

    # -- paths ------------------------------------------------------------------------------
    def path(
        self, start: Pos, target: Pos, blocked: frozenset[Pos] = frozenset()
    ) -> tuple[Pos, ...] | None:
        """A* path of cells from ``start`` to a cell that can use ``target``, not entering
        ``blocked``; cached per ``(start, target, blocked)``. None when there is none."""
        key = (start, target, blocked)
        try:
            return self._paths[key]
        except KeyError:
            pass
        if len(self._paths) > 200_000:
            self._paths.clear()
        goals = [c for c, _ in self.access.get(target, ())]
        found = astar(self.floor, start, goals, blocked)
        result = None if found is None else tuple(found)
        self._paths[key] = result
        return result

    def actions(
        self, start: Pos, orientation: Pos, target: Pos, blocked: frozenset[Pos] = frozenset()
    ) -> list[int] | None:
        """The actions that use ``target`` from ``start`` facing ``orientation``: the moves of
        the A* path, a turn to face the target if needed, then INTERACT (None: unreachable)."""
        path = self.path(start, target, blocked)
        if path is None:
            return None
        out = [self.move_action[a, b] for a, b in zip(path, path[1:], strict=False)]
        face = self.face[path[-1], target]
        facing = ORIENTATIONS[out[-1]] if out else orientation
        if ORIENTATIONS[face] != facing:
            out.append(face)
        out.append(INTERACT)
        return out

    def travel(self, start: Pos, target: Pos, blocked: frozenset[Pos] = frozenset()) -> int:
        """Length in cells of the A* path of :meth:`path` (:data:`INF` if there is none)."""
        found = self.path(start, target, blocked)
        return INF if found is None else len(found) - 1

    def path_to_cell(
        self, start: Pos, cell: Pos, blocked: frozenset[Pos] = frozenset()
    ) -> list[Pos] | None:
        """A* path of cells from ``start`` to the floor cell ``cell`` avoiding ``blocked``."""
        return astar(self.floor, start, (cell,), blocked)

    def refuge(self, pos: Pos, blocked: frozenset[Pos]) -> tuple[Pos, int] | None:
        """The nearest cell other than ``pos`` whose removal leaves the floor connected,
        reachable without entering ``blocked``, and its distance in cells (cached)."""
        key = (pos, blocked)
        if key in self._refuges:
            return self._refuges[key]
        result = None
        dist = {pos: 0}
        queue = deque([pos])
        while queue:
            p = queue.popleft()
            if p != pos and p not in self.articulation:
                result = (p, dist[p])
                break
            for _, q in self.neighbors[p]:
                if q not in dist and q not in blocked:
                    dist[q] = dist[p] + 1
                    queue.append(q)
        self._refuges[key] = result
        return result

    # -- recipes ----------------------------------------------------------------------------
    def useful(self, ingredients: tuple[str, ...]) -> tuple[str, ...]:
        """Ingredient kinds (sorted) that keep a pot holding ``ingredients`` on the way to an
        order."""
        key = recipe(ingredients)
        out = self._useful.get(key)
        if out is None:
            layout = self.layout
            kinds = []
            if len(key) < layout.max_ingredients:
                for kind in ("onion", "tomato"):
                    more = recipe((*key, kind))
                    if any(_contains(order, more) for order in layout.order_set):
                        kinds.append(kind)
            out = self._useful[key] = tuple(kinds)
        return out


def _contains(order: tuple[str, ...], part: tuple[str, ...]) -> bool:
    rest = list(order)
    for k in part:
        if k not in rest:
            return False
        rest.remove(k)
    return True


_KITCHENS: WeakKeyDictionary[Layout, Kitchen] = WeakKeyDictionary()


def kitchen(layout: Layout) -> Kitchen:
    """The cached :class:`Kitchen` of a layout (built on first use)."""
    k = _KITCHENS.get(layout)
    if k is None:
        k = _KITCHENS[layout] = Kitchen(layout)
    return k


# -- world views ----------------------------------------------------------------------------


class Pot(NamedTuple):
    """A pot's soup as a planner sees it; ``remaining`` is ticks until ready while cooking."""

    ingredients: tuple[str, ...] = ()
    state: str = "empty"  # empty, idle, cooking or ready
    remaining: int = 0


EMPTY_POT = Pot()


@dataclass(slots=True)
class World:
    """What a planner knows: agents' cells, facings and held kinds; loose objects by kind
    (cells of counters holding them); every pot's soup. ``timestep`` in ticks."""

    timestep: int
    positions: tuple[Pos, ...]
    orientations: tuple[Pos, ...]
    held: tuple[str | None, ...]
    loose: dict[str, list[Pos]] = field(default_factory=dict)
    pots: dict[Pos, Pot] = field(default_factory=dict)


def _soup_pot(ingredients: tuple[str, ...], cooking_tick: int, cook_time: int) -> Pot:
    if cooking_tick < 0:
        return Pot(ingredients, "idle" if ingredients else "empty")
    if cooking_tick >= cook_time:
        return Pot(ingredients, "ready")
    return Pot(ingredients, "cooking", cook_time - cooking_tick)


def world_from_state(layout: Layout, state: GameState) -> World:
    """The world view of the true state."""
    pots = dict.fromkeys(layout.pot_positions, EMPTY_POT)
    pot_set = kitchen(layout).pot_set
    loose: dict[str, list[Pos]] = {}
    for pos, obj in state.objects.items():
        if pos in pot_set:
            pots[pos] = _soup_pot(obj.ingredients, obj.cooking_tick, obj.cook_time)
        else:
            loose.setdefault(obj.kind, []).append(pos)
    return _world(state.timestep, state.players, loose, pots)


def world_from_belief(
    belief: Belief, observation: Observation, seen_at: np.ndarray | None = None
) -> World:
    """The world view of a tracker's ``Belief``; agents come from the observation.

    Agents' cells, facings and held objects are always observed, so they are read from
    ``observation.players``; objects come from the belief (those believed to exist). With
    ``seen_at`` (an ``(H, W)`` array of the tick each cell was last in view) a believed object
    whose cell was in view after the object was last seen is left out: it was not there.
    """
    layout = belief.layout
    pots = dict.fromkeys(layout.pot_positions, EMPTY_POT)
    pot_set = kitchen(layout).pot_set
    loose: dict[str, list[Pos]] = {}
    for o in belief.objects.values():
        if not o.exists or o.holder is not None:
            continue
        pos = o.position
        if seen_at is not None and seen_at[pos[1], pos[0]] > o.last_seen:
            continue
        if pos not in pot_set:
            loose.setdefault(o.kind, []).append(pos)
        elif o.kind == "soup":
            ingredients = tuple(o.ingredients)
            if o.cook_state == "cooking":
                pots[pos] = Pot(ingredients, "cooking", max(1, o.cook_time - o.cook_tick))
            elif o.cook_state == "ready":
                pots[pos] = Pot(ingredients, "ready")
            elif ingredients:
                pots[pos] = Pot(ingredients, "idle")
    return _world(observation.timestep, observation.players, loose, pots)


def _world(timestep: int, players: Sequence[Any], loose: dict[str, list[Pos]],
           pots: dict[Pos, Pot]) -> World:
    """A World from players (the state's or an observation's: position, orientation, held)."""
    return World(
        timestep,
        tuple(p.position for p in players),
        tuple(p.orientation for p in players),
        tuple(None if p.held is None else p.held.kind for p in players),
        loose,
        pots,
    )


# -- motion ---------------------------------------------------------------------------------


class Mover:
    """One agent's motion: reach a cell that uses a target, face it, then act.

    Plans around the teammates (their cells are obstacles) and replans every decision. When
    the detour around a teammate is more than ``slack`` cells longer than the direct path, or
    a teammate with a lower index is within 2 cells (so two agents do not dodge the same way
    in step), it first waits up to ``patience`` decisions for the teammate to move.

    When no path around a teammate exists, it walks up to the teammate along the direct path
    and waits ``patience`` decisions; then the agent with the shorter way to a refuge (ties:
    the higher agent index) steps aside into it and waits there until its way is free and
    either no teammate is within 2 cells or ``patience`` decisions have passed (at most
    ``3 * patience``); after ``3 * patience`` blocked decisions it steps aside anyway. An agent
    that only waits (``act(..., interact=False)``) steps aside likewise when a teammate has
    stayed within 2 cells of it for ``patience`` decisions; one with nothing to do (``target``
    None) parks out of the way (:attr:`Kitchen.parking`).

    When a move fails because two agents stepped into one cell, the higher index waits one
    decision; after repeated failures each waits with probability 1/2 (from ``seed``);
    likewise, after ``3 * patience`` decisions without getting closer to its target it waits
    with probability 1/2 per decision. All counts are decisions.
    """

    def __init__(
        self, agent: int, patience: int = 3, slack: int = 2, seed: int | None = None
    ) -> None:
        self.agent = agent
        self.patience = patience
        self.slack = slack
        self._rng = np.random.default_rng(seed)
        self.reset()

    def reset(self) -> None:
        """Forget the blocked counters, the last move and any refuge."""
        self.blocked = 0
        self.crowded = 0
        self.bumps = 0
        self.refuge: Pos | None = None
        self.held_at_refuge = 0
        self._moved_from: Pos | None = None
        self._target: Pos | None = None
        self._best = INF
        self.stalled = 0

    def act(
        self, k: Kitchen, world: World, target: Pos | None, interact: bool = True
    ) -> int:
        """The action that brings this agent closer to using ``target`` (INTERACT once there
        and facing it, if ``interact``; STAY there otherwise). ``target`` None: stay put."""
        pos = world.positions[self.agent]
        if self._moved_from == pos:
            self.bumps += 1
            if self._give_way(world, pos):
                self._moved_from = None
                return STAY
        else:
            self.bumps = 0
        action = self._act(k, world, target, interact)
        moves = action < 4 and (pos[0] + ORIENTATIONS[action][0],
                                pos[1] + ORIENTATIONS[action][1]) in k.floor
        self._moved_from = pos if moves else None
        return action

    def _defers(self, world: World, pos: Pos) -> bool:
        """Whether a teammate with a lower index is within 2 cells (it detours first)."""
        return any(
            abs(p[0] - pos[0]) + abs(p[1] - pos[1]) <= 2
            for p in world.positions[: self.agent]
        )

    def _give_way(self, world: World, pos: Pos) -> bool:
        """After a move that failed (two agents stepped into one cell): the higher index waits
        a decision; after repeated bumps either waits with probability 1/2."""
        near = [i for i, p in enumerate(world.positions)
                if i != self.agent and abs(p[0] - pos[0]) + abs(p[1] - pos[1]) <= 2]
        if not near:
            return False
        if self.bumps == 1:
            return self.agent > min(near)
        return bool(self._rng.random() < 0.5)

    def _act(self, k: Kitchen, world: World, target: Pos | None, interact: bool) -> int:
        me = self.agent
        pos = world.positions[me]
        others = frozenset(p for i, p in enumerate(world.positions) if i != me)
        if self.refuge is not None:
            action = self._at_refuge(k, pos, others, target)
            if action is not None:
                return action
        if target is None:
            return self._park(k, pos, others)
        face = k.face.get((pos, target))
        if face is not None:
            self.blocked = 0
            if ORIENTATIONS[face] != world.orientations[me]:
                return face
            if interact:
                return INTERACT
            return self._wait(k, pos, others)
        direct = k.target_distance(pos, target)
        if target != self._target or direct < self._best:
            self._target, self._best, self.stalled = target, direct, 0
        else:
            self.stalled += 1
            if self.stalled > 3 * self.patience and self._rng.random() < 0.5:
                return STAY
        path = k.path(pos, target, others)
        if path is not None:
            extra = len(path) - 1 - direct
            if (
                extra <= 0
                or self.blocked >= self.patience
                or (extra <= self.slack and not self._defers(world, pos))
            ):
                self.blocked = 0
                return k.move_action[pos, path[1]]
        self.blocked += 1
        if path is None:
            if self.blocked > self.patience and self._should_yield(k, world, pos, others):
                return self._step_aside(k, pos, others)
            straight = k.path(pos, target)
            if straight is not None and len(straight) > 1 and straight[1] not in others:
                return k.move_action[pos, straight[1]]
        return STAY

    def _park(self, k: Kitchen, pos: Pos, others: frozenset[Pos]) -> int:
        if pos not in k.parking:
            spots = [c for c in k.parking if c not in others]
            if spots:
                spot = min(spots, key=lambda c: (k.distance(pos, c), c))
                if k.distance(pos, spot) < INF:
                    action = self._toward(k, pos, spot, others)
                    if action != STAY:
                        return action
        return self._wait(k, pos, others)

    def _wait(self, k: Kitchen, pos: Pos, others: frozenset[Pos]) -> int:
        if any(k.distance(pos, o) <= 2 for o in others):
            self.crowded += 1
            if self.crowded > self.patience:
                self.crowded = 0
                return self._step_aside(k, pos, others)
        else:
            self.crowded = 0
        return STAY

    def _should_yield(self, k: Kitchen, world: World, pos: Pos, others: frozenset[Pos]) -> bool:
        """Whether this agent is the one to step aside: the nearby teammate has the longer
        way to a refuge, or as long and a lower index (or it has been blocked too long)."""
        if self.blocked > 3 * self.patience:
            return True
        mine = k.refuge(pos, others)
        if mine is None:
            return False
        me = self.agent
        for i, p in enumerate(world.positions):
            if i == me or k.distance(pos, p) > 2:
                continue
            theirs = k.refuge(p, frozenset(q for j, q in enumerate(world.positions) if j != i))
            if theirs is None or theirs[1] > mine[1] or (theirs[1] == mine[1] and i < me):
                return True
            return False
        return True

    def _step_aside(self, k: Kitchen, pos: Pos, others: frozenset[Pos]) -> int:
        found = k.refuge(pos, others)
        self.blocked = 0
        if found is None:
            return STAY
        self.refuge = found[0]
        self.held_at_refuge = 0
        return self._toward(k, pos, self.refuge, others)

    def _at_refuge(
        self, k: Kitchen, pos: Pos, others: frozenset[Pos], target: Pos | None
    ) -> int | None:
        if pos != self.refuge:
            action = self._toward(k, pos, self.refuge, others)
            if action == STAY:
                self.refuge = None
                return None
            return action
        self.held_at_refuge += 1
        free = target is None or k.path(pos, target, others) is not None
        alone = all(k.distance(pos, o) > 2 for o in others)
        held = self.held_at_refuge
        if (free and (alone or held > self.patience)) or held > 3 * self.patience:
            self.refuge = None
            return None
        return STAY

    @staticmethod
    def _toward(k: Kitchen, pos: Pos, cell: Pos, others: frozenset[Pos]) -> int:
        path = k.path_to_cell(pos, cell, others)
        if path is None or len(path) < 2:
            return STAY
        return k.move_action[pos, path[1]]
