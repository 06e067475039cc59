"""The network job's studies (coupling.commands.network.job): zero-length tubes join the valve to the channel
(the tubing's share)."""

from _paths import ROOT

from coupling.commands.network import load_network
from coupling.options import RunOptions

NOCACHE = RunOptions(cache_dir=None)


# the network files among the examples (examples/ also holds design files, e.g. the valves with a liquid side)
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.toml") if "[network]" in p.read_text(encoding="utf-8"))


def test_zero_length_tubes_join_the_valve_to_the_channel():
    """The tubing-share study's network: tubes of length 0 vanish, the solenoid outlet becomes
    the channel inlet, and the responses get faster (the tube's R and C are gone)."""
    from coupling.commands.network.assembly import assemble
    from coupling.commands.network.job import tube_share

    net = load_network(EXAMPLES[0], options=NOCACHE, law_override="linear_fit")  # eight_valve_line
    short = net.with_tube_length(0.0)
    a, a0 = assemble(net), assemble(short)
    assert a0.n_nodes == a.n_nodes - sum(n for ln in net.lines if ln.kind == "tube" for n in a.segments[ln.name])
    assert a0.node_names[a0.valve_node[0]] in ("sv_out", "port")
    res = net.simulate()
    share = tube_share(net, res)
    assert all(0.5 < r["share_close"] < 1 and 0.5 < r["share_open"] < 1 for r in share.values())
