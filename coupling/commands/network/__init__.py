"""Pneumatic control networks (``pneumact network``): supplies, 3/2 solenoid valves, tubing, on-chip
channels and many membrane actuators integrated as one stiff ODE system.

``network = load_network(path); result = network.simulate()``; the outputs are written by
:func:`coupling.commands.network.outputs.write_network_outputs`. The TBC model of :mod:`coupling.system.tbc` is
the one-node special case (a lumped channel after one valve).
"""

from .model import Network, load_network, network_from_mapping
from .spec import NetworkError, template_text

__all__ = ["Network", "load_network", "network_from_mapping", "NetworkError", "template_text"]
