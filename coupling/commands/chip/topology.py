"""The control graph of a chip: element and node names, the channels of a control connection
(a net's per-sink paths merged into a tree) and each node's on-chip distance from its port."""

from __future__ import annotations

import heapq
import math
import re
from dataclasses import dataclass

from coupling.files.parchmint import Connection

#: Two points closer than this [m] are the same point when per-sink paths are merged.
SAME_POINT_M = 1e-9


class Names:
    """Network element and node names from component ids: no spaces, slashes, commas, # or @, unique."""

    def __init__(self) -> None:
        self.used: set[str] = set()

    def new(self, text: str) -> str:
        base = re.sub(r"[/\\,#@\s\"']", "_", text) or "_"
        name, k = base, 1
        while name in self.used:
            k += 1
            name = f"{base}~{k}"
        self.used.add(name)
        return name


def node_name(text: str) -> str:
    """The node of a component (or a composite's port): ``node.<id>``, unsafe characters replaced."""
    return "node." + re.sub(r"[/\\,#@\s\"']", "_", text)


@dataclass
class Channel:
    """A control channel: its ``name``, the nodes it joins, its length and width [m]."""

    name: str
    start: str
    end: str
    length_m: float
    width_m: float


def _same(p, q) -> bool:
    return math.dist(p, q) <= SAME_POINT_M


def _shared_length(a: tuple, b: tuple) -> float:
    """Length [m] of the common start of two polylines from the same point."""

    def marks(poly):
        s, out = 0.0, [0.0]
        for p, q in zip(poly, poly[1:]):
            s += math.dist(p, q)
            out.append(s)
        return out

    def at(poly, cum, s):
        for k in range(len(poly) - 1):
            if s <= cum[k + 1] + SAME_POINT_M:
                seg = cum[k + 1] - cum[k]
                f = 0.0 if seg == 0 else min(1.0, max(0.0, (s - cum[k]) / seg))
                return (poly[k][0] + f * (poly[k + 1][0] - poly[k][0]), poly[k][1] + f * (poly[k + 1][1] - poly[k][1]))
        return poly[-1]

    if not a or not b or not _same(a[0], b[0]):
        return 0.0
    ca, cb = marks(a), marks(b)
    end = min(ca[-1], cb[-1])
    breaks = sorted({s for s in ca + cb if s <= end} | {end})
    shared = 0.0
    for s in breaks[1:]:
        if not _same(at(a, ca, s), at(b, cb, s)):
            return shared
        shared = s
    return shared


def tree(routes: list[tuple[str, tuple, float]], root: str, name: str, names: Names, width: float):
    """Channels of a net whose per-sink paths (``(sink node, polyline, length)``) start at ``root``:
    a shared stretch is one channel, a junction where paths part, a branch per sink."""
    n = len(routes)
    shared = [
        [routes[i][2] if i == j else _shared_length(routes[i][1], routes[j][1]) for j in range(n)] for i in range(n)
    ]
    channels: list[Channel] = []
    junctions = [0]

    def grow(group: list[int], s0: float, start: str) -> None:
        if len(group) == 1:
            i = group[0]
            channels.append(
                Channel(names.new(f"{name}.{len(channels) + 1}"), start, routes[i][0], routes[i][2] - s0, width)
            )
            return
        s1 = min(shared[i][j] for i in group for j in group if i != j)
        ending = [i for i in group if routes[i][2] <= s1 + SAME_POINT_M]
        if s1 - s0 > SAME_POINT_M or ending:
            if ending:
                node = routes[ending[0]][0]
            else:
                junctions[0] += 1
                node = node_name(f"{name}.j{junctions[0]}")
            channels.append(Channel(names.new(f"{name}.{len(channels) + 1}"), start, node, s1 - s0, width))
            for i in ending[1:]:  # sinks at the same point: joined by channels of no length
                channels.append(Channel(names.new(f"{name}.{len(channels) + 1}"), node, routes[i][0], 0.0, width))
            start = node
        rest = [i for i in group if i not in ending]
        clusters: list[list[int]] = []
        for i in rest:  # paths that share more than s1 go on together
            for c in clusters:
                if shared[i][c[0]] > s1 + SAME_POINT_M:
                    c.append(i)
                    break
            else:
                clusters.append([i])
        for c in clusters:
            grow(c, s1, start)

    grow(list(range(n)), 0.0, root)
    return channels


def connection_channels(c: Connection, source, sinks, width, node, names, warnings, fail) -> list[Channel]:
    """The channels of one control connection from ``source`` to ``sinks``."""
    root = node(source)
    if len(sinks) == 1:
        length = c.path_m
        if length is None and c.routes:
            length = c.routes[0].length_m
        if length is None:
            raise fail(f"connection `{c.id}` gives no routed path (params.segments, paths or wayPoints)")
        return [Channel(names.new(c.id), root, node(sinks[0]), length, width)]
    routes = []
    for t in sinks:
        r = next((r for r in c.routes if r.sink is not None and r.sink.component == t.component), None)
        if r is None:
            break
        routes.append((node(t), r.points_m, r.length_m))
    if len(routes) == len(sinks):
        return tree(routes, root, c.id, names, width)
    if c.path_m is None:
        raise fail(f"connection `{c.id}` gives no routed path (params.segments, paths or wayPoints)")
    warnings.append(
        f"connection `{c.id}`: no path per sink; one channel of its routed length {c.path_m * 1e3:g} mm "
        "with every sink at its end"
    )
    junction = node_name(f"{c.id}.end")
    out = [Channel(names.new(c.id), root, junction, c.path_m, width)]
    out += [Channel(names.new(f"{c.id}.{k + 1}"), junction, node(t), 0.0, width) for k, t in enumerate(sinks)]
    return out


def distances(channels: list[Channel], roots: dict[str, str]) -> dict[str, tuple[float, str]]:
    """Shortest on-chip distance of every node from a port node and that port's id (Dijkstra)."""
    adj: dict[str, list[tuple[str, float]]] = {}
    for ch in channels:
        adj.setdefault(ch.start, []).append((ch.end, ch.length_m))
        adj.setdefault(ch.end, []).append((ch.start, ch.length_m))
    best: dict[str, tuple[float, str]] = {}
    heap = [(0.0, n, port) for n, port in sorted(roots.items())]
    while heap:
        d, n, port = heapq.heappop(heap)
        if n in best:
            continue
        best[n] = (d, port)
        for m, length in adj.get(n, []):
            if m not in best:
                heapq.heappush(heap, (d + length, m, port))
    return best
