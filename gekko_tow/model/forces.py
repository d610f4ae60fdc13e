"""Forces on the cable and drogue (paper Section II, eqs. 2-10).

Every function takes a math namespace ``ns`` (:mod:`gekko_tow.model.mathns`) so the
same lines serve the numpy integrator and the GEKKO model.  Angles of attack
never appear explicitly: ``sin α`` and ``cos α`` are written through
``‖v × l‖`` and ``v · l`` so that no ``acos`` or unit vector is evaluated at a
degenerate state (zero airspeed, a link parallel to the flow).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..checks import SLACK_SMOOTHING, Choice, check_fields, checked
from .mathns import Vec, cross, dot, scale, smooth_norm

# Guards of the smooth norms: far below any physical value in this problem.
LENGTH_EPS = 1e-6   # m
SPEED_EPS = 1e-3    # m/s
AREA_RATE_EPS = 1e-3  # m²/s, for ‖v × l‖

LIFT_DIRECTIONS = ("crossflow", "printed")
SLACK_MODELS = ("linear", "tension_only")


@dataclass(frozen=True)
class CableModel:
    """The modelling choices the paper leaves open.

    Parameters
    ----------
    lift : {"crossflow", "printed"}
        ``"crossflow"`` points the link's lift along the normal force of the
        cross-flow decomposition, ``+((v×l)×v)`` — upwards for a cable that
        trails behind and below; ``"printed"`` is eq. 8 as printed, with the
        opposite sign.
    slack : {"linear", "tension_only"}
        ``"linear"`` is the paper's spring, which pushes when shorter than
        ℓ0; ``"tension_only"`` is a smooth one-sided spring (what the optimiser
        uses: with a pushing spring it finds folded-cable solutions).
    slack_smoothing : float
        Width of the one-sided spring's rounding, as a strain, in (0, 0.1).

    Raises
    ------
    ScenarioError
        For a choice outside those listed.
    """

    lift: str = checked(Choice(LIFT_DIRECTIONS), "crossflow")
    slack: str = checked(Choice(SLACK_MODELS), "linear")
    slack_smoothing: float = checked(SLACK_SMOOTHING, 1e-3)

    def __post_init__(self):
        check_fields(self)

    @property
    def lift_sign(self) -> float:
        """+1 for cross-flow lift, −1 for eq. 8 as printed: the sign applied to e_Lj."""
        return 1.0 if self.lift == "crossflow" else -1.0


def link_tension(ns, l: Vec, length, rest_length: float, stiffness: float, model: CableModel) -> Vec:
    """Force on joint j from joint j-1 through link j (eq. 1), ``l = p_{j-1} - p_j``.

    ``length`` is the (smooth) stretched length ‖l‖.
    """
    magnitude = tension_magnitude(ns, length, rest_length, stiffness, model)
    return scale(ns.named(magnitude / length), l)


def tension_magnitude(ns, length, rest_length: float, stiffness: float, model: CableModel):
    """Signed tension (N): negative means the linear spring is pushing."""
    strain = (length - rest_length) / rest_length
    if model.slack == "tension_only":
        strain = 0.5 * (strain + ns.sqrt(strain * strain + model.slack_smoothing ** 2))
    return stiffness * rest_length * strain


# C_f of eq. 5 switches branch at M_p = 0.4; the low-Mach branch is the model below it.
# These vehicles fly below M ≈ 0.07, so the model keeps only that branch, and every
# simulation (hence every replay) checks the limit (:func:`gekko_tow.simulate`).
FRICTION_MACH_LIMIT = 0.4


def friction_length(mach_parallel_length, length):
    """ℓ C_f, eq. 5's low-Mach branch (M_p < :data:`FRICTION_MACH_LIMIT`), from M_p ℓ = |v·l|/a.

    0.038 ℓ - 0.0425 M_p ℓ: the same line as C_f = 0.038 - 0.0425 M_p, without the quotient.
    """
    return 0.038 * length - 0.0425 * mach_parallel_length


def normal_coefficient(mach_normal):
    """C_n of eq. 6."""
    return 1.17 + mach_normal / 40 - mach_normal ** 2 / 4 + 5 * mach_normal ** 3 / 8


def parallel_mach(ns, l: Vec, length, v: Vec, speed_of_sound: float):
    """M_p = |v·l| / (ℓ a): the link's Mach number along its axis."""
    c = dot(v, l)
    return ns.sqrt(c * c + (SPEED_EPS * LENGTH_EPS) ** 2) / (length * speed_of_sound)


def link_aerodynamics(ns, l: Vec, length, v: Vec, air_density: float, diameter: float,
                      speed_of_sound: float, model: CableModel) -> Vec:
    """Drag plus lift on one link (eqs. 2-4, 7-10).

    With s = ‖v×l‖, c = v·l, V = ‖v‖, ℓ = ‖l‖:  sin α = s/(Vℓ), cos α = c/(Vℓ),
      D = -½ρd [C_f ℓ V v + C_n s³ v / (V² ℓ²)]
      L = ±½ρd C_n s c ((v×l)×v) / (V² ℓ²)
    The lift is invariant to the link's orientation sign (c and (v×l)×v flip
    together).  ``length`` is the smooth ‖l‖.  Shared sub-expressions are named
    (GEKKO Intermediates), which makes APM's derivatives much cheaper (measured
    with the low-Mach C_f: 0.66-0.84× APM's CPU time per IPOPT iteration).
    """
    v = tuple(ns.named(x) for x in v)
    vxl = tuple(ns.named(x) for x in cross(v, l))
    s = ns.named(smooth_norm(ns, vxl, AREA_RATE_EPS))
    c = ns.named(dot(v, l))
    vv = ns.named(dot(v, v) + SPEED_EPS ** 2)
    speed = ns.named(ns.sqrt(vv))
    inverse = ns.named(1 / (vv * length * length))  # 1 / (V² ℓ²)
    mach_parallel_length = ns.sqrt(c * c + (SPEED_EPS * LENGTH_EPS) ** 2) / speed_of_sound  # M_p ℓ
    cn = ns.named(normal_coefficient(s / (length * speed_of_sound)))
    q = 0.5 * air_density * diameter
    drag_factor = ns.named(-q * (friction_length(mach_parallel_length, length) * speed
                                 + cn * s ** 3 * inverse))
    lift_factor = ns.named(model.lift_sign * q * cn * s * c * inverse)
    lift_dir = cross(vxl, v)
    return tuple(drag_factor * v[i] + lift_factor * lift_dir[i] for i in range(3))


def drogue_aerodynamics(ns, v: Vec, air_density: float, lift_coefficient: float,
                        drag_coefficient: float, wing_area: float) -> Vec:
    """Drogue lift and drag; lift along -((v×e3)×v), i.e. up for level flight.

    -((v×e3)×v) = (v_n v_d, v_e v_d, -(v_n² + v_e²)), of norm ‖v‖‖v_h‖, so
      L = ½ρ C_L S ‖v‖ (v_n v_d, v_e v_d, -‖v_h‖²) / ‖v_h‖
    """
    vv = dot(v, v) + SPEED_EPS ** 2
    hh = ns.named(v[0] * v[0] + v[1] * v[1])
    horizontal = ns.sqrt(hh + SPEED_EPS ** 2)
    q = ns.named(0.5 * air_density * wing_area * ns.sqrt(vv))
    lift_factor = ns.named(q * lift_coefficient / horizontal)
    drag_factor = -q * drag_coefficient
    lift_dir = (v[0] * v[2], v[1] * v[2], -hh)
    return tuple(drag_factor * v[i] + lift_factor * lift_dir[i] for i in range(3))
