"""What a calibration is configured with: the fixed constants of the fit (the groups per
section, the bounds, the pull, the loss's scale, the set it writes), the options of one
calibration (`Config`, frozen; `cli.main` builds it from the command line) and the state one
calibration changes as it goes (`State`: the skin hinges, the starts, the tried points).
Nothing here is a module global that changes."""

import dataclasses
import math
import pathlib

from .. import measured

REF = measured.load("parameters/reference.toml")
SECTION_A = range(1, 6)
SENSITIVITY_INTERNODE = {"A": 4, "B": 8}
GROUPS = {"A": ["skin_transversal", "skin_longitudinal", "skin_longitudinal_stiffness", "core", "skin_particles",
                "skin_geometry_contact", "core_particles"],
          "B": ["skin_transversal", "skin_longitudinal", "skin_longitudinal_stiffness", "skin_particles"]}
EXPERIMENTS = ("SC", "LC", "TB", "DC")
DC_INTERNODES = (1, 10)  # the only measured DC works (4.2.5)
PERTURBATION = 0.5
BOUNDS = (math.log(0.02), math.log(5.0))
# Per-group bounds (the others: BOUNDS). A stiffer tool contact is the point of
# skin_geometry_contact; up to 400 so that it can hold the tool contact at Table 5.4's E_P
# (k = 1 / skin_particles) for a skin E_P down to its bound. skin_particles may go to 0.005
# once the tool contact has its own factor: the skin–skin and skin–core contacts then only
# stand in for the compaction of the overfilled SC gap (docs/calibration.md).
GROUP_BOUNDS = {"skin_geometry_contact": (math.log(0.5), math.log(400.0)),
                "skin_particles": (math.log(0.005), math.log(5.0))}
PULL = 0.05
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
# The scale at which a robust loss (Config.loss) turns from quadratic to slower growth: the
# report's 15 % band.
LOSS_SCALE = math.log(1.15)
SET_NAME = "calibrated-coarse"
OUT_TOML = measured.DATA / "parameters" / f"{SET_NAME}.toml"


@dataclasses.dataclass(frozen=True)
class Config:
    """The options of one calibration, fixed for its whole run (`cli.main` builds it from the
    command line and a start set; the defaults are the plain fit from the reference set)."""

    # The Section B pith is modelled (`--pith`, or a start set with it): every run gets
    # `pith=1` and Section B fits the core groups too.
    pith: bool = False
    # The ear's restitution is one body's (`--ear-body-restitution`, or a set with it).
    ear_body: bool = False
    # The seeds every realised point runs at (`--seeds`): its features are their mean, the
    # model figure comparable with a measured mean over 10 stalks (docs/calibration.md, "The
    # score at other seeds"). The sensitivities run at the first seed only: each is a ratio of
    # two runs at one seed.
    seeds: tuple = (0,)
    # The least-squares loss of the fit step (`--loss`): "linear" (plain least squares, the
    # fits up to fit 8) or a robust one of scipy.optimize.least_squares, which turns from
    # quadratic to slower growth at LOSS_SCALE = ln 1.15, the report's 15 % band: a metric the
    # coarse model cannot reach (SC F +110 % at IN-10, TB DoP +550 % at IN-9) then stops
    # dragging the factors that could bring the rest within 15 %. The pull towards the
    # reference goes through the same loss, so it weakens beyond |ln k| ≈ 2.8.
    loss: str = "linear"
    # The parameter set written (and rewritten in place by --ec-only, --ed-only).
    out_toml: pathlib.Path = OUT_TOML


@dataclasses.dataclass
class State:
    """What one calibration learns and decides as it runs, per internode p (each written into
    the set's `[fit.IN-p]` table)."""

    # The skin's plastic hinge (`--skin-yield-strains`; ours, 7.3 names it as missing): p →
    # yield strain ε_y of its skin_longitudinal bonds (elastic–plastic law, no hardening);
    # σ_y = ε_y E_B. Absent = elastic (Table 5.4). From the start set, and set by the
    # candidate step.
    yield_strain: dict = dataclasses.field(default_factory=dict)
    # The hinge's plastic modulus as a fraction of E_B (`--try P:...,skin_hardening=h`): p → h,
    # H = h E_B, h < 0 softens (the hinge loses strength with plastic flow, down to zero: the
    # collapsed V-zone of a brittle upper internode, whose TB force falls after its first
    # peak); absent = 0, perfectly plastic. Only with a yield strain. As yield_strain.
    skin_hardening: dict = dataclasses.field(default_factory=dict)
    # p → which factors its fit started from, when --neighbour-starts or --start-at chose.
    start_from: dict = dataclasses.field(default_factory=dict)
    # p → {try_<n>: the --try text}, written into its fit table.
    tried: dict = dataclasses.field(default_factory=dict)


def section(p):
    return "A" if p in SECTION_A else "B"


def groups(cfg, sec):
    """The fitted groups of a section: GROUPS, and the core (core, core_particles) in Section B with the pith."""
    return GROUPS[sec] + (["core", "core_particles"] if cfg.pith and sec == "B" else [])


def bond_ref(cls):
    return REF["bond_class"][cls]
