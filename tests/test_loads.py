"""Loads resolved on nodes, and runs driven by them: forces, work, prescribed velocities."""
import numpy as np
import pytest

from gdem_fracture.errors import InputError
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.loads.nodal import resolve_traction, resolve_velocity
from gdem_fracture.scene import (BoxSelector, Constant, PlaneSelector, SmoothRamp, TractionLoad,
                                          VelocityLoad)
from gdem_fracture.stable_dt import stable_time_step
from helpers_systems import box_mesh, continuum, particles

H = 0.01


def _bar(make):
    return make(box_mesh((2, 2, 6), h=H))  # 2 x 2 x 6 cm, z from 0 to 0.06


@pytest.mark.parametrize("make", [particles, continuum])
def test_traction_total_force_is_traction_times_area(make):
    system = _bar(make)
    top = PlaneSelector(point=(0, 0, 0.06), normal=(0, 0, 1), tolerance=1e-9)
    load = resolve_traction(system, TractionLoad(faces=top, direction=(0.0, 0.0, -1.0),
                                                 time_function=Constant(2.0e6)), 0)
    np.testing.assert_allclose(load.area, 0.02 * 0.02)
    np.testing.assert_allclose(load.force_at(0.0).sum(axis=1), [0, 0, -2.0e6 * 4e-4])
    pressure = resolve_traction(system, TractionLoad(faces=top, direction="inward_normal",
                                                     time_function=Constant(1.0)), 0)
    np.testing.assert_allclose(pressure.unit_force.sum(axis=1), [0, 0, -4e-4], atol=1e-15)


def test_a_selector_that_picks_nothing_is_a_clear_error():
    system = _bar(particles)
    nowhere = BoxSelector(lo=(1.0, 1.0, 1.0), hi=(2.0, 2.0, 2.0))
    with pytest.raises(InputError, match="selects no surface face"):
        resolve_traction(system, TractionLoad(faces=nowhere, direction=(0, 0, 1), time_function=Constant(1.0)), 0)
    with pytest.raises(InputError, match="selects no node"):
        resolve_velocity(system, VelocityLoad(nodes=nowhere, direction=(0, 0, 1), time_function=Constant(1.0)), 0)


@pytest.mark.parametrize("make", [particles, continuum])
def test_prescribed_velocity_moves_the_nodes_and_the_ledger_closes(make):
    system = _bar(make)
    bottom = PlaneSelector(point=(0, 0, 0), normal=(0, 0, 1), tolerance=1e-9)
    top = PlaneSelector(point=(0, 0, 0.06), normal=(0, 0, 1), tolerance=1e-9)
    ramp = SmoothRamp(value=1.0, duration=2e-5)
    pull = resolve_velocity(system, VelocityLoad(nodes=top, direction=(0, 0, 1), time_function=ramp,
                                                 components=(2,)), 0)
    hold = resolve_velocity(system, VelocityLoad(nodes=bottom, direction=(0, 0, 0),
                                                 time_function=Constant(0.0)), 1)
    dt = 0.9 * stable_time_step(system).dt_stable
    integ = ExplicitIntegrator(system, [], [pull, hold], dt)
    integ.advance_to(4e-5)
    led = integ.measure()
    v = integ.state.v
    np.testing.assert_allclose(v[2, pull.nodes], 1.0)
    np.testing.assert_allclose(v[:, hold.nodes], 0.0)
    # the pulled end moved by the integral of the ramp: 1 m/s x (t - 1e-5 s)
    np.testing.assert_allclose(integ.state.u[2, pull.nodes], integ.state.time - 1e-5, rtol=1e-3)
    assert led.external_work > 0
    largest = max(led.kinetic, led.tet_strain + led.bond, led.external_work)
    assert abs(led.residual) < 1e-3 * largest
