"""The declared stages of a step (gdem_fracture.stages): a scene carries only what it needs, and
the fused sweep is chosen from the stages' and the law's declared properties."""
import constitutive
from constitutive.failure import get_criterion
from gdem_fracture.integrator import ExplicitIntegrator
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.scene import MaterialSpec
from gdem_fracture.stages import fusable, step_stages
from gdem_fracture.systems import ContinuumSystem, Failure, ParticleSystem

ALU = MaterialSpec(2789.0, 72.8e9, 0.33)
K = 100 * 72.8e9 / 1e-3
BILINEAR = dict(stiffness=K, strength_normal=20e6, strength_shear=20e6, G_Ic=50.0, G_IIc=50.0, bk_eta=2.0)


def mesh():
    return structured_box((2, 2, 3), (0.02, 0.02, 0.03))


def names(stages):
    return [s.name for s in stages]


def test_the_thesis_bond_scene_is_fused_and_carries_no_failure_stage():
    system = ParticleSystem(mesh(), ALU, constitutive.get_law("linear_elastic"), {"stiffness": K})
    stages = step_stages(system, tractions=[object()])
    assert names(stages) == ["kick_drift", "reset", "tet_forces", "bonds", "tractions", "kick", "ledger"]
    assert fusable(stages)
    assert ExplicitIntegrator(system, [], [], 1e-9)._fused is not None


def test_a_damage_law_with_failure_has_its_stages_and_is_not_fused_for_a_declared_reason():
    law = constitutive.get_law("bilinear")
    system = ParticleSystem(mesh(), ALU, law, law.parameter_values(BILINEAR),
                            failure=Failure(get_criterion("damage_reaches_one"), {}))
    stages = step_stages(system, velocities=[object()], damping=10.0)
    assert names(stages) == ["kick_drift", "reset", "tet_forces", "bonds", "contact", "failure", "damping", "kick",
                             "prescribed_velocities", "ledger"]
    bonds = stages[3]
    assert not bonds.fusable and "history" in bonds.why_not
    assert not fusable(stages)


def test_continuum_steps_have_no_bond_stage_and_fuse_only_in_small_strain():
    small = step_stages(ContinuumSystem(mesh(), ALU, corotational=False))
    corot = step_stages(ContinuumSystem(mesh(), ALU, corotational=True))
    assert "bonds" not in names(small) and fusable(small)
    assert not fusable(corot) and "co-rotated" in corot[2].why_not
