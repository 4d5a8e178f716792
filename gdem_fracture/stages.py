"""The stages of one explicit step, declared: what a scene's step does, and whether it can be fused.

A step (velocity Verlet, ``gdem_fracture.integrator``) is the list :func:`step_stages` returns
for a system and its loads; a scene carries only the stages it needs (no bond stage on a
continuum, no failure stage without a criterion, no damping stage at alpha = 0, ...). Each
stage states whether the fused compiled sweep (``kernels.fused``) implements it; the fused
sweep runs a scene exactly when every one of its stages is fusable, so the choice follows
from the stages and from the law's declaration (``TractionSeparationLaw.linear`` and friends),
never from a law's name. ``summary.json`` lists the stages of the run and whether it was fused.

    kick_drift -> reset -> tet_forces -> [bonds] -> [contact] -> [failure] -> [tractions]
      -> [damping] -> kick -> [prescribed_velocities] -> ledger -> (record, at output steps)
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Stage:
    name: str
    does: str          # one line: what it computes
    fusable: bool      # the fused sweep implements it
    why_not: str = ""  # when not fusable: the declared property that prevents it


def _bond_stage(system) -> Stage:
    """The bond stage of a particle system, fusable when its law is linear and isotropic."""
    from gdem_fracture.kernels.fused import linear_isotropic_stiffness

    law = system.law
    does = f"face-bond tractions of law '{law.name}' ({law.quadrature} quadrature)"
    if system._pfield.shape[0] != 0:
        return Stage("bonds", does, False, "per-bond parameter fields")
    if getattr(system, "_fast", None) is None:
        return Stage("bonds", does, False, "the law has history or needs the bond frame")
    if linear_isotropic_stiffness(law, system._scalar_parameters()) is None:
        return Stage("bonds", does, False, "the law is not declared linear with k_n = k_t (TractionSeparationLaw.linear)")
    return Stage("bonds", does, True)


def step_stages(system, tractions=(), velocities=(), damping: float = 0.0) -> tuple[Stage, ...]:
    """The stages of one step of ``system`` with these loads, in order."""
    kind = system.kind
    stages = [Stage("kick_drift", "v += dt/2 a, u += dt v", True),
              Stage("reset", "forces to zero", True)]
    if kind == "continuum":
        small = not system.corotational and getattr(system, "_bsr", None) is not None
        stages.append(Stage("tet_forces", "elastic forces of the shared-node tets" +
                            (" (assembled small-strain stiffness)" if small else " (co-rotated)"), small,
                            "" if small else "co-rotated continuum tets"))
    else:
        stages.append(Stage("tet_forces", "constant-strain forces of each particle tet" +
                            (" (co-rotated)" if system.corotational else ""), True))
        stages.append(_bond_stage(system))
        if system.contact.shape[1]:
            stages.append(Stage("contact", "compression-only contact of unbonded and deleted faces", False,
                                "contact"))
        if system.failure is not None:
            stages.append(Stage("failure", f"criterion '{system.failure.criterion.name}': failed bonds deleted and "
                                "logged", False, "a failure criterion"))
    if tractions:
        stages.append(Stage("tractions", f"{len(tractions)} traction load(s) on boundary faces", True))
    if damping:
        stages.append(Stage("damping", f"mass-proportional damping, alpha = {damping:g} 1/s", False,
                            "mass-proportional damping"))
    stages.append(Stage("kick", "v += dt/2 a", True))
    if velocities:
        stages.append(Stage("prescribed_velocities", f"{len(velocities)} prescribed-velocity set(s) imposed, "
                            "their work and reactions", False, "prescribed velocities"))
    stages.append(Stage("ledger", "external work, impulse, constraint work", True))
    return tuple(stages)


def fusable(stages) -> bool:
    """The fused sweep applies when every stage is fusable."""
    return all(s.fusable for s in stages)


def describe(stages) -> list[dict]:
    """The stages as summary.json lists them."""
    return [{"name": s.name, "does": s.does, "fusable": s.fusable, **({"why_not": s.why_not} if s.why_not else {})}
            for s in stages]
