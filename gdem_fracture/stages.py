"""The stages of one explicit step, declared: what a scene's step does, and whether it can be fused.

A step (velocity Verlet, ``gdem_fracture.integrator``) is the list :func:`step_stages` returns
for a system and its loads; a scene carries only the stages it needs (no bond stage on a
continuum, no failure stage without a criterion, no damping stage at alpha = 0, ...). Each
stage states whether the fused compiled sweep (``kernels.fused``) implements it; the fused
sweep runs a scene exactly when every one of its stages is fusable, so the choice follows
from the stages and from the law's declaration (``TractionSeparationLaw.frame_free``, its
history: ``kernels.codegen.per_tet_obstacles``), never from a law's name nor from linearity.
``summary.json`` lists the stages of the run and whether it was fused.

    kick_drift -> reset -> tet_forces -> [bonds] -> [contact] -> [general_contact] -> [failure] -> [tractions]
      -> [damping] -> [stiffness_damping] -> [local_damping] -> kick -> [prescribed_velocities]
      -> ledger -> [kinetic_damping] -> (record, at output steps)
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
    """The bond stage of a particle system, fusable when each tet can evaluate its own side of its
    bonds: a frame-free law without history and no per-bond parameter field (any such law, linear
    or not: the fused sweep inlines the law's own traction)."""
    from gdem_fracture.kernels.codegen import per_tet_obstacles

    law = system.law
    does = f"face-bond tractions of law '{law.name}' ({law.quadrature} quadrature)"
    why = per_tet_obstacles(law, system.kernel_spec.field_parameters)
    return Stage("bonds", does, not why, "; ".join(why))


def step_stages(system, tractions=(), velocities=(), damping: float = 0.0, *, local_damping: float = 0.0,
                stiffness_damping: float = 0.0, kinetic_damping: bool = False) -> tuple[Stage, ...]:
    """The stages of one step of ``system`` with these loads, in order (the damping kinds:
    ``gdem_fracture.damping``)."""
    kind = system.kind
    stages = [Stage("kick_drift", "v += dt/2 a, u += dt v", True),
              Stage("reset", "forces to zero", True)]
    if kind == "continuum":
        small = not system.corotational and getattr(system, "_bsr", None) is not None
        stages.append(Stage("tet_forces", "elastic forces of the shared-node tets" +
                            (" (assembled small-strain stiffness)" if small else " (co-rotated)"), small,
                            "" if small else "co-rotated continuum tets"))
    elif kind == "adaptive":
        stages.append(Stage("tet_forces", "elastic forces of the shared-node tets" +
                            (" (co-rotated)" if system.corotational else
                             " (assembled small-strain stiffness, rebuilt at each split)"), False,
                            "an adaptive mesh (its nodes split)"))
        if not system.extrinsic:  # an intrinsic law on pre-designated faces, nothing inserted
            stages.append(Stage("cohesive_faces", f"law '{system.law.name}' on the {system.n_bonded} bonded faces "
                                "(intrinsic, with its contact)", False, "cohesive faces"))
        else:
            stages.append(Stage("cohesive_faces", f"law '{system.law.name}' on the inserted faces (extrinsic, "
                                "with its contact)", False, "inserted cohesive faces"))
            stages.append(Stage("insertion", f"faces at their strength ({system.law.strength}) inserted every "
                                f"{system.check_interval} step(s), their vertices split", False, "cohesive insertion"))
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
    gc = getattr(system, "general_contact", None)
    if gc is not None:  # [contact]: after the internal forces (and the bonds' own contact), before the failure check
        at = next((i for i, s in enumerate(stages) if s.name == "failure"), len(stages))
        stages.insert(at, Stage("general_contact", gc.describe(), False,
                                "general contact (a pair list rebuilt as the surface moves)"))
    if tractions:
        stages.append(Stage("tractions", f"{len(tractions)} traction load(s) on boundary faces", True))
    if damping:
        stages.append(Stage("damping", f"mass-proportional damping, alpha = {damping:g} 1/s", False,
                            "mass-proportional damping"))
    if stiffness_damping:
        stages.append(Stage("stiffness_damping", f"stiffness-proportional damping, beta = {stiffness_damping:g} s: "
                            "f -= beta K v (tets' element stiffness, bonds' elastic stiffness x (1 - D))", False,
                            "stiffness-proportional damping (a second stiffness product on v every step)"))
    if local_damping:
        stages.append(Stage("local_damping", f"local non-viscous damping, c = {local_damping:g}: f -= c |f| sign(v) "
                            "on each free dof", False,
                            "local damping (needs the step's total force before the kick)"))
    stages.append(Stage("kick", "v += dt/2 a", True))
    if velocities:
        stages.append(Stage("prescribed_velocities", f"{len(velocities)} prescribed-velocity set(s) imposed, "
                            "their work and reactions", False, "prescribed velocities"))
    stages.append(Stage("ledger", "external work, impulse, constraint work", True))
    if kinetic_damping:
        stages.append(Stage("kinetic_damping", "kinetic damping: free velocities zeroed when the kinetic energy "
                            "passes a peak", False, "kinetic damping (the total kinetic energy every step)"))
    return tuple(stages)


def fusable(stages) -> bool:
    """The fused sweep applies when every stage is fusable."""
    return all(s.fusable for s in stages)


def describe(stages) -> list[dict]:
    """The stages as summary.json lists them."""
    return [{"name": s.name, "does": s.does, "fusable": s.fusable, **({"why_not": s.why_not} if s.why_not else {})}
            for s in stages]
