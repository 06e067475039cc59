r"""Assembly of a network into gas nodes and links (the graph the solver integrates).

- Every line (tube, channel) is split at its actuators into pieces; a distributed piece of
  length ℓ with N segments becomes N + 1 nodes at the segment ends joined by N laminar links of
  R(ℓ)/N; the end nodes carry V(ℓ)/(2N), interior nodes V(ℓ)/N (a second-order, conservative
  finite-volume chain). A lumped piece is one link R(ℓ) with its whole volume on the downstream
  node (the TBC's lumping); a lumped piece straight after a solenoid whose outlet has no other
  gas volume becomes the valve's series resistance (the TBC's "valve + channel" flow law:
  :meth:`cfd_surrogate.valve.PoppetValve.mass_flow_kg_s` with ``ri_pa_s_per_m3``).
- A zero-length tube or piece joins its two end nodes (union-find), so "the same network with
  zero-length tubes" is the same file with ``length_mm = 0``.
- Actuator chambers add their gas volume and their membrane law to the node at their position.
- Laminar links carry the isothermal compressible Poiseuille flow
  ṁ = (p_a² − p_b²)/(2 R_s T R) (White, *Viscous Fluid Flow*, §3-4; physics.md §3.1).
- Tube segments may carry gas inertia: then the segment's mass flow is a state,
  L_m dṁ/dt = p_a − p_b − R ṁ/ρ̄, L_m = (4/3) ℓ/A (the Poiseuille profile's momentum factor),
  ρ̄ = (p_a + p_b)/(2 R_s T), whose steady state is the law above (the telegraph equation in the
  limit of many segments). ``inertance = "auto"`` switches it on when its time L/R exceeds
  ``accuracy`` × the tube's RC time (:func:`_inertance_ratio`); channels never need it (L/R ∝ h²).

The result, :class:`Assembly`, holds index arrays (SI) and the Jacobian sparsity pattern of the
state vector [node masses, supplied mass, vented mass].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .elements import Line, segments_for_accuracy

__all__ = ["Assembly", "assemble", "NetworkError"]

from .spec import NetworkError


class _Union:
    def __init__(self):
        self.parent: dict[str, str] = {}

    def add(self, a: str) -> None:
        self.parent.setdefault(a, a)

    def find(self, a: str) -> str:
        self.add(a)
        while self.parent[a] != a:
            self.parent[a] = self.parent[self.parent[a]]
            a = self.parent[a]
        return a

    def join(self, a: str, b: str) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


@dataclass
class LinePiece:
    """One piece of a line between two named nodes (for the figures: positions of its nodes)."""

    line: str
    kind: str
    start_m: float
    nodes: list[int] = field(default_factory=list)  # node indices along the piece
    positions_m: list[float] = field(default_factory=list)


@dataclass(eq=False)
class Assembly:
    """Nodes and links of a network (module docstring); all SI."""

    node_names: list[str]
    volume_m3: np.ndarray  # fixed gas volume per node
    actuator_nodes: dict[int, list]  # node -> [Actuator, ...]
    link_a: np.ndarray
    link_b: np.ndarray
    link_r: np.ndarray  # Pa·s/m³
    link_l: np.ndarray  # mass-flow inertance (4/3) ℓ/A [1/m]; 0: none
    valve_node: list[int]  # per solenoid, its outlet node
    valve_series_r: list[float]  # per solenoid, lumped series resistance
    segments: dict[str, list[int]]  # line -> N per piece (0 for lumped)
    pieces: list[LinePiece]
    components: list[int]  # node -> connected component id
    notes: list[str] = field(default_factory=list)

    @property
    def n_nodes(self) -> int:
        return len(self.node_names)

    @property
    def inertial(self) -> np.ndarray:
        """Indices of the links that carry their mass flow as a state (inertance > 0)."""
        return np.flatnonzero(self.link_l > 0)

    def sparsity(self, n_quadrature: int = 2):
        """Jacobian pattern of d[m, ṁ_inertial, M_sup, M_vent]/dt w.r.t. the same states."""
        from scipy.sparse import lil_matrix

        n, inert = self.n_nodes, self.inertial
        nq = inert.size
        size = n + nq + n_quadrature
        s = lil_matrix((size, size), dtype=np.int8)
        for i in range(n + nq):
            s[i, i] = 1
        state = {int(j): n + q for q, j in enumerate(inert)}
        for j, (a, b) in enumerate(zip(self.link_a, self.link_b)):
            if j in state:
                k = state[j]
                s[a, k] = s[b, k] = s[k, a] = s[k, b] = 1
            else:
                s[a, b] = s[b, a] = 1
        for k in self.valve_node:
            for q in range(n_quadrature):
                s[n + nq + q, k] = 1
        return s.tocsr()

    def node(self, name: str) -> int:
        return self.node_names.index(name)


def assemble(net) -> Assembly:
    """Build the node/link graph of a :class:`coupling.commands.network.model.Network`."""
    uf = _Union()
    mu = net.gas.viscosity_pa_s
    vol: dict[str, float] = {}
    links: list[tuple[str, str, float]] = []
    lumped_after: list[tuple[str, str, float, float]] = []  # (start, end, R, V)
    pieces_named: list[tuple[str, str, list[str], list[float]]] = []
    segments: dict[str, list[int]] = {}
    notes: list[str] = []

    def addv(node: str, v: float) -> None:
        vol[node] = vol.get(node, 0.0) + v

    line_names = {ln.name for ln in net.lines}
    by_channel: dict[str, list] = {}
    for a in net.actuators:
        ln = next((x for x in net.lines if x.name == a.channel), None)
        if ln is None or ln.kind != "channel":
            raise NetworkError(
                f"`actuator` {a.name!r}: `channel` = {a.channel!r} is not a [[channel]] "
                f"(channels: {', '.join(x.name for x in net.lines if x.kind == 'channel') or 'none'})"
            )
        if a.position_m > ln.length_m * (1 + 1e-12):
            raise NetworkError(
                f"`actuator` {a.name!r}: `position_um` = {a.position_m * 1e6:g} is outside the "
                f"allowed range 0 … {ln.length_m * 1e6:g} (the length of channel {ln.name!r})"
            )
        by_channel.setdefault(a.channel, []).append(a)
    actuator_at: dict[str, list] = {}
    for ln in net.lines:
        for nm in (ln.start, ln.end):
            if nm in line_names:
                raise NetworkError(f"`{ln.kind}` {ln.name!r}: node name {nm!r} is also a line's name")
        end = ln.end if ln.end else f"{ln.name}:end"
        acts = sorted(by_channel.get(ln.name, []), key=lambda a: a.position_m)
        cuts = [(0.0, ln.start)]
        for a in acts:
            node = ln.start if a.position_m == 0 else end if a.position_m >= ln.length_m else a.name
            cuts.append((min(a.position_m, ln.length_m), node))
            actuator_at.setdefault(node, []).append(a)
        cuts.append((ln.length_m, end))
        segments[ln.name] = []
        for (x0, n0), (x1, n1) in zip(cuts[:-1], cuts[1:]):
            uf.add(n0)
            uf.add(n1)
            ell = x1 - x0
            if ell <= 0:
                uf.join(n0, n1)
                continue
            r = ln.resistance_pa_s_per_m3(mu, ell)
            v = ln.volume_m3(ell)
            if ln.model == "lumped":
                segments[ln.name].append(0)
                lumped_after.append((n0, n1, r, v))
                pieces_named.append((ln.name, ln.kind, [n0, n1], [x0, x1]))
                continue
            n = ln.segments or segments_for_accuracy(net.accuracy)
            segments[ln.name].append(n)
            names = [n0] + [f"{ln.name}@{(x0 + ell * i / n) * 1e3:.6g}mm" for i in range(1, n)] + [n1]
            xs = [x0 + ell * i / n for i in range(n + 1)]
            for i, nm in enumerate(names):
                uf.add(nm)
                addv(nm, v / n * (0.5 if i in (0, n) else 1.0))
            inert = 0.0
            if ln.kind == "tube" and (
                ln.inertance == "on" or (ln.inertance == "auto" and _inertance_ratio(ln, net.gas) > net.accuracy)
            ):
                inert = 4.0 / 3.0 * (ell / n) / ln.area_m2
            for i in range(n):
                links.append((names[i], names[i + 1], r / n, inert))
            pieces_named.append((ln.name, ln.kind, names, xs))
    for node, acts in actuator_at.items():
        for a in acts:
            addv(node, a.chamber_volume_m3)
    outlets = {}
    for sv in net.solenoids:
        uf.add(sv.outlet)
        addv(sv.outlet, sv.dead_volume_m3)
        outlets[sv.outlet] = sv
    # resolve merged volumes and actuators onto roots
    root_vol: dict[str, float] = {}
    for nm, v in vol.items():
        root_vol[uf.find(nm)] = root_vol.get(uf.find(nm), 0.0) + v
    for nm in list(uf.parent):
        root_vol.setdefault(uf.find(nm), 0.0)
    # lumped pieces: volume downstream; a lumped piece after a valve outlet with no gas becomes
    # the valve's series resistance
    series: dict[str, float] = {}
    redirect: dict[str, str] = {}
    for n0, n1, r, v in lumped_after:
        r0, r1 = uf.find(n0), uf.find(n1)
        root_vol[r1] += v
        sv_here = [sv for sv in net.solenoids if uf.find(sv.outlet) == r0]
        other_links = any(uf.find(a) == r0 or uf.find(b) == r0 for a, b, _, _ in links)
        if sv_here and root_vol[r0] == 0.0 and not other_links and len(sv_here) == 1:
            series[sv_here[0].name] = series.get(sv_here[0].name, 0.0) + r
            redirect[r0] = r1
        else:
            links.append((n0, n1, r, 0.0))
    roots = sorted({uf.find(nm) for nm in uf.parent} - set(redirect), key=list(uf.parent).index)
    index = {r: i for i, r in enumerate(roots)}

    def idx(nm: str) -> int:
        r = uf.find(nm)
        return index[redirect.get(r, r)]

    volume = np.array([root_vol[r] for r in roots])
    act_nodes: dict[int, list] = {}
    for node, acts in actuator_at.items():
        act_nodes.setdefault(idx(node), []).extend(acts)
    la, lb, lr, ll = [], [], [], []
    for a, b, r, inert in links:
        ia, ib = idx(a), idx(b)
        if ia == ib:
            continue
        la.append(ia)
        lb.append(ib)
        lr.append(r)
        ll.append(inert)
    for i, r in enumerate(roots):
        if volume[i] <= 0.0:
            raise NetworkError(
                f"node {r!r} has no gas volume (attach a tube, channel or actuator, or give the "
                "solenoid a `dead_volume_nl`)"
            )
    valve_node = [idx(sv.outlet) for sv in net.solenoids]
    pieces = []
    for line, kind, names, xs in pieces_named:
        p = LinePiece(line, kind, xs[0])
        p.nodes = [idx(nm) for nm in names]
        p.positions_m = xs
        pieces.append(p)
    # connected components (links and valve outlets)
    comp = list(range(len(roots)))

    def cf(i):
        while comp[i] != i:
            comp[i] = comp[comp[i]]
            i = comp[i]
        return i

    for a, b in zip(la, lb):
        comp[cf(a)] = cf(b)
    components = [cf(i) for i in range(len(roots))]
    for line in net.lines:
        if line.kind == "tube" and line.length_m > 0 and line.model == "distributed":
            tau_l = _inertance_ratio(line, net.gas)
            on = line.inertance == "on" or (line.inertance == "auto" and tau_l > net.accuracy)
            notes.append(
                f"tube {line.name}: gas inertance {'included' if on else 'neglected'} "
                f"({line.inertance}); its time L/R is {tau_l:.2g} of the tube's RC time"
            )
    return Assembly(
        node_names=[redirect.get(r, r) for r in roots],
        volume_m3=volume,
        actuator_nodes=act_nodes,
        link_a=np.array(la, dtype=int),
        link_b=np.array(lb, dtype=int),
        link_r=np.array(lr, dtype=float),
        link_l=np.array(ll, dtype=float),
        valve_node=valve_node,
        valve_series_r=[series.get(sv.name, 0.0) for sv in net.solenoids],
        segments=segments,
        pieces=pieces,
        components=components,
        notes=notes,
    )


def _inertance_ratio(line: Line, gas) -> float:
    """(L/R)/(R C) of a tube at 1 atm: gas inertance L = (4/3) ρ ℓ/A of Poiseuille flow against
    the line's own diffusion time R C (C = V/p). Small ratios mean inertia does not matter."""
    p = 101325.0
    rho = p / gas.rt_j_kg
    R = line.resistance_pa_s_per_m3(gas.viscosity_pa_s)
    L = 4.0 / 3.0 * rho * line.length_m / line.area_m2
    C = line.volume_m3() / p
    return (L / R) / (R * C) if R * C > 0 else 0.0
