"""Routed paths of ParchMint connections: the length of a connection's route and the polylines it
is measured on (:class:`Routes`, a part of the reader)."""

from __future__ import annotations

import math

from .model import UM_PER_M, Route, Terminal
from .model import json_path as _jpath


class Routes:
    """The route readers of :class:`coupling.files.parchmint.reader._Reader` (they use its
    ``point`` and ``warn``)."""

    def routes(self, item: dict, sinks: tuple[Terminal, ...], where) -> tuple[Route, ...]:
        """The per-sink polylines of ``paths[]`` (malformed ones are skipped; :meth:`route` warns)."""
        out = []
        paths = item.get("paths") or []
        for k, path in enumerate(paths if isinstance(paths, list) else []):
            wps = path.get("wayPoints") if isinstance(path, dict) else None
            at = [*where, "paths", k, "wayPoints"]
            pts = [self.point(q, [*at, e]) for e, q in enumerate(wps)] if isinstance(wps, list) else [None]
            if not pts or None in pts:
                continue
            points = [(x / UM_PER_M, y / UM_PER_M) for x, y in pts]
            points = [q for j, q in enumerate(points) if j == 0 or q != points[j - 1]]
            sink = path.get("sink")
            named = sink.get("component") if isinstance(sink, dict) else None
            match = [t for t in sinks if t.component == named]
            port = sink.get("port") if isinstance(sink, dict) else None
            exact = [t for t in match if t.port == port]
            out.append(Route((exact or match or [None])[0], tuple(points)))
        return tuple(out)

    def route(self, item: dict, params: dict, where) -> tuple[float | None, tuple]:
        """Routed length [m] of a connection and the polylines it is measured on, points in [m]
        (see :class:`Connection`); ``(None, ())`` if no route is given."""
        segments: list[tuple[tuple[float, float], tuple[float, float]]] = []
        polylines: list[tuple[tuple[float, float], ...]] = []
        given = params.get("segments") or []
        if not isinstance(given, list):
            self.warn(f"{_jpath([*where, 'params', 'segments'])}: not a list of segments; ignored")
            given = []
        for k, seg in enumerate(given):
            at = [*where, "params", "segments", k]
            ends = [self.point(p, [*at, e]) for e, p in enumerate(seg)] if isinstance(seg, list) else []
            if len(ends) == 2 and None not in ends:
                segments.append((ends[0], ends[1]))
                polylines.append((ends[0], ends[1]))
            else:
                self.warn(f"{_jpath(at)}: not a segment [[x, y], [x, y]]; ignored")
        paths = item.get("paths") or []
        for k, path in enumerate(paths if isinstance(paths, list) else []):
            at = [*where, "paths", k, "wayPoints"]
            wps = path.get("wayPoints") if isinstance(path, dict) else None
            pts = [self.point(q, [*at, e]) for e, q in enumerate(wps)] if isinstance(wps, list) else [None]
            if None in pts:
                self.warn(f"{_jpath(at)}: not a list of points [x, y]; ignored")
                continue
            segments += list(zip(pts, pts[1:]))
            if len(pts) > 1:
                polylines.append(tuple(pts))
        if not segments:
            wps = params.get("wayPoints") or []
            named = [
                (params.get("start"), ["params", "start"]),
                *((q, ["params", "wayPoints", e]) for e, q in enumerate(wps if isinstance(wps, list) else [])),
                (params.get("end"), ["params", "end"]),
            ]
            pts = [self.point(q, [*where, *at]) for q, at in named]
            if None in pts:
                return None, ()
            segments = list(zip(pts, pts[1:]))
            polylines = [tuple(pts)]
        in_m = tuple(tuple((x / UM_PER_M, y / UM_PER_M) for x, y in line) for line in polylines)
        return _union_length(segments) / UM_PER_M, in_m


def _union_length(segments) -> float:
    """Total length of the union of straight segments (in their unit): collinear axis-aligned pieces that
    overlap (the shared trunk of a net's paths) count once."""
    horizontal: dict[float, list[tuple[float, float]]] = {}
    vertical: dict[float, list[tuple[float, float]]] = {}
    oblique = set()
    for (x0, y0), (x1, y1) in segments:
        if (x0, y0) == (x1, y1):
            continue
        if y0 == y1:
            horizontal.setdefault(y0, []).append((min(x0, x1), max(x0, x1)))
        elif x0 == x1:
            vertical.setdefault(x0, []).append((min(y0, y1), max(y0, y1)))
        else:
            oblique.add(tuple(sorted(((x0, y0), (x1, y1)))))
    total = sum(math.dist(a, b) for a, b in oblique)
    for lines in (horizontal, vertical):
        for intervals in lines.values():
            end = -math.inf
            for lo, hi in sorted(intervals):
                if hi > end:
                    total += hi - max(lo, end)
                    end = hi
    return total
