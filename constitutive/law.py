"""The traction-separation law interface.

A law works in the bond's local frame only: it receives the normal opening
``dn`` and the two tangential openings ``ds1, ds2`` of one integration point
(one node pair of a bond face), its parameters and its history variables, and
returns the local tractions and the new history variables. It never sees
nodes, rotations or meshes; the engine's bond kernel does the kinematics,
calls the law and assembles the nodal forces.

The function must be a *pure function of scalars* so that numba can inline it
into the bond kernel (a user's law runs at compiled speed, never through
Python per bond):

    def traction(dn, ds1, ds2, <param_1>, ..., <param_p>, <state_1>, ..., <state_s>):
        ...
        return tn, ts1, ts2, <new_state_1>, ..., <new_state_s>

Units: openings in m, tractions in Pa, stiffnesses in N/m^3 (traction per
separation -- see the unit trap in docs/units.md).
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Callable

from constitutive.errors import LawError


@dataclass(frozen=True)
class Parameter:
    """One declared law parameter: name, SI unit, meaning and valid range."""

    name: str
    unit: str
    meaning: str
    minimum: float = -math.inf
    maximum: float = math.inf
    minimum_inclusive: bool = False
    default: float | None = None

    def validate(self, value, law_name: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise LawError(
                f"bond law '{law_name}' parameter '{self.name}' must be a number in {self.unit}, got {value!r}",
                f"write e.g. {self.name} = 1.0e3",
            )
        v = float(value)
        lo_ok = v >= self.minimum if self.minimum_inclusive else v > self.minimum
        if not (math.isfinite(v) and lo_ok and v <= self.maximum):
            raise LawError(
                f"bond law '{law_name}' parameter '{self.name}' = {v:g} {self.unit} is out of range {self.range_text()}",
                f"give {self.meaning} a value in {self.range_text()}",
            )
        return v

    def range_text(self) -> str:
        lo = "[" if self.minimum_inclusive else "("
        return f"{lo}{self.minimum:g}, {self.maximum:g}]"


@dataclass(frozen=True)
class StateVariable:
    """One declared history variable of a law (per integration point)."""

    name: str
    initial: float
    meaning: str


@dataclass(frozen=True)
class TractionSeparationLaw:
    """Declaration of a traction-separation law.

    traction: the pure scalar function described in the module docstring.
    elastic_stiffness: (params dict) -> (k_normal, k_tangential) in N/m^3,
        the initial (largest) stiffness, used for the stable time step.
    energy: optional pure scalar function with the same arguments as ``traction``
        (the state being the *new* state after the step) returning
        ``(recoverable, dissipated)`` energy per unit area (J/m^2) of one integration
        point: the elastic energy stored now, and the energy dissipated so far. Laws with
        history must give it (the energy ledger needs it); for a law without, it defaults
        to the elastic 1/2 t . opening.
    damage_state: name of the state variable holding the damage D in [0, 1] (monotone),
        or "" for laws without damage. A failure criterion "damage reaches 1" reads it.
    quadrature: "consistent" (F_i = A/12 (2 t_i + t_j + t_k), the thesis's form, exact for
        a linear law) or "lumped" (F_i = A/3 t_i, nodal quadrature: the usual choice for
        softening laws, no spurious traction oscillations).
    """

    name: str
    description: str
    parameters: tuple[Parameter, ...]
    state: tuple[StateVariable, ...]
    traction: Callable
    elastic_stiffness: Callable[[dict], tuple[float, float]]
    reference: str = ""
    # True when the law treats the three opening components alike
    # (t_i = g(|opening|, state) * opening_i, e.g. the isotropic linear bond): the
    # kernel may then evaluate it in global axes and skip building the bond frame.
    frame_free: bool = False
    # True when the traction is linear in the opening with the declared elastic stiffness,
    # t_n = k_n dn and t_s = k_t ds, and no history: with k_n = k_t (and no per-bond fields,
    # failure or contact) the engine may run the fused linear step instead of the law's own
    # bond loop. The engine checks the claim on the law's own traction before relying on it.
    linear: bool = False
    energy: Callable | None = None
    damage_state: str = ""
    quadrature: str = "consistent"
    # Optional (added for the softening laws): a check of the parameters *together*
    # (dict -> None, raises LawError), e.g. "the stiffness is too low for this G_c: the law
    # would snap back"; called by parameter_values after each value passed its own range.
    check_parameters: Callable[[dict], None] | None = None
    # Optional: the closed-form energy per unit area (J/m^2) that a monotonic, proportional
    # opening in the direction (n, s1, s2) dissipates up to full separation,
    # (params dict, n, s1, s2) -> G_c; math.inf if that opening never separates the bond.
    # Used by the failure criteria docs, the tests (G_c within 0.5 %) and the docs table.
    fracture_energy: Callable[[dict, float, float, float], float] | None = None
    state_names: tuple[str, ...] = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "state_names", tuple(s.name for s in self.state))
        expected = ["dn", "ds1", "ds2"] + [p.name for p in self.parameters] + [s.name for s in self.state]
        got = list(inspect.signature(self.traction).parameters)
        if got != expected:
            raise TypeError(
                f"law '{self.name}': traction() arguments {got} do not match the declaration {expected}"
            )
        if self.energy is not None:
            got_e = list(inspect.signature(self.energy).parameters)
            if got_e != expected:
                raise TypeError(f"law '{self.name}': energy() arguments {got_e} do not match {expected}")
        if self.state and self.energy is None:
            raise TypeError(f"law '{self.name}' has history variables and must declare energy()")
        if self.damage_state and self.damage_state not in self.state_names:
            raise TypeError(f"law '{self.name}': damage_state '{self.damage_state}' is not a state variable")
        if self.linear and self.state:
            raise TypeError(f"law '{self.name}' declares linear = True but has history variables")
        if self.quadrature not in ("consistent", "lumped"):
            raise TypeError(f"law '{self.name}': quadrature must be 'consistent' or 'lumped'")

    def parameter_values(self, given: dict) -> dict[str, float]:
        """Validate scenario values against the declaration; return name -> value."""
        known = {p.name: p for p in self.parameters}
        for key in given:
            if key not in known:
                from difflib import get_close_matches

                near = get_close_matches(key, list(known), n=1)
                hint = f"did you mean '{near[0]}'?" if near else f"valid parameters: {', '.join(known)}"
                raise LawError(f"bond law '{self.name}' has no parameter '{key}'", hint)
        values = {}
        for p in self.parameters:
            if p.name in given:
                values[p.name] = p.validate(given[p.name], self.name)
            elif p.default is not None:
                values[p.name] = p.default
            else:
                raise LawError(
                    f"bond law '{self.name}' needs parameter '{p.name}' ({p.meaning}, {p.unit})",
                    f"add {p.name} = <value> to the [bond] section",
                )
        if self.check_parameters is not None:
            self.check_parameters(values)
        return values
