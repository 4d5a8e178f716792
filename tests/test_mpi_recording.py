"""What the recorders read (SeriesRecorder.nodes_read), in one process: a distributed run gathers
only those nodes on rank 0 (gdem_fracture.parallel.run), so each built-in recorder must give the
same row, bit for bit, from a state that is NaN everywhere else. The runs on 2 ranks:
tests/test_mpi.py."""
from pathlib import Path

import numpy as np
import pytest

import gdem_fracture as gf
from gdem_fracture.errors import InputError
from gdem_fracture.integrator import ExplicitIntegrator, State
from gdem_fracture.loads.nodal import resolve_loads
from gdem_fracture.recording import (DampingRecorder, GaugeRecorder, ReactionRecorder, SectionRecorder,
                                     SeriesRecorder, nodes_read_by)

DCB = Path(__file__).resolve().parents[1] / "scenarios" / "dcb_mode1_coarse.toml"


class _Masked:
    """An integrator as rank 0's view of a distributed run: the state NaN except at given nodes."""

    def __init__(self, integ, nodes: dict):
        self.system, self.velocities, self.ledger = integ.system, integ.velocities, integ.ledger
        arrays = []
        for name in ("u", "v", "f"):
            a = np.full_like(getattr(integ.state, name), np.nan)
            a[:, nodes[name]] = getattr(integ.state, name)[:, nodes[name]]
            arrays.append(a)
        self.state = State(*arrays, integ.state.time, integ.state.step)

    def reactions(self):
        return ExplicitIntegrator.reactions(self)


class _Declared(SeriesRecorder):
    name, units = "node_7", "m"

    def prepare(self, system):
        return (3,)

    def sample(self, integ):
        return integ.state.u[:, 7].copy()

    def nodes_read(self, system):
        return {"u": np.array([7, 3])}


class _Silent(_Declared):
    def nodes_read(self, system):
        return None


def test_each_built_in_recorder_reads_only_the_nodes_it_declares():
    sim = gf.Simulation.from_toml(DCB, ["output.sections=[0.01, 0.04]", "output.section_axis=x"])
    scene, system = sim.scene, sim.build().system
    tractions, velocities = resolve_loads(system, scene.loads)
    integ = ExplicitIntegrator(system, tractions, velocities, 8e-8, damping=scene.model.damping)
    integ.advance_to(2e-5)  # 250 steps: the loads have moved the arms
    sections = SectionRecorder(scene.output.sections, scene.output.section_axis)
    series = [ReactionRecorder(velocities), GaugeRecorder(scene.output.gauges), DampingRecorder(), _Declared()]
    sections.prepare(system)
    for r in series:
        r.prepare(system)
    wanted = nodes_read_by([sections, *series], system)
    assert set(wanted) == {"u", "v", "f"} and 0 < wanted["u"].size < system.n_nodes // 10
    assert 7 in wanted["u"] and 3 in wanted["u"]
    view = _Masked(integ, wanted)
    for a, b in zip(sections.sample(integ), sections.sample(view)):
        assert np.abs(a).max() > 0.0
        np.testing.assert_array_equal(b, a)
    for r in series:
        np.testing.assert_array_equal(r.sample(view), r.sample(integ), err_msg=r.name)
    assert np.abs(series[0].sample(integ)).max() > 0.0 and np.abs(series[1].sample(integ)).max() > 0.0
    # each recorder alone: no more than it needs
    assert DampingRecorder().nodes_read(system) == {}
    assert set(sections.nodes_read(system)) == {"u", "v"} and set(series[0].nodes_read(system)) == {"f"}
    # a recorder that does not say (the SeriesRecorder default, or None): every node
    assert nodes_read_by([sections, _Silent()], system) is None
    assert SeriesRecorder().nodes_read(system) is None
    assert nodes_read_by([object()], system) is None  # no such method at all
    assert {k: v.size for k, v in nodes_read_by([], system).items()} == {"u": 0, "v": 0, "f": 0}


def test_a_nodes_read_with_a_wrong_key_or_node_is_refused():
    system = gf.Simulation.from_toml(DCB).build().system

    class Key(_Declared):
        def nodes_read(self, system):
            return {"x": np.array([1])}

    class Outside(_Declared):
        def nodes_read(self, system):
            return {"u": np.array([system.n_nodes])}

    with pytest.raises(InputError, match="not a state array"):
        nodes_read_by([Key()], system)
    with pytest.raises(InputError, match="outside"):
        nodes_read_by([Outside()], system)
