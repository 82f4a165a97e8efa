"""Calibration of the default (coarse) resolution against the thesis's measurements, with
scipy, through the MaizeLab FMU (fmpy). Writes data/parameters/calibrated-coarse.toml.

    python -m maizedem.calibrate [--iterations 2] [--jobs 2] [--start SET.toml] [--pith]
                                 [--internodes 6,7,8,9,10] [--neighbour-starts | --tool-contact-at-reference]
                                 [--start-at P:GROUP=K,...] [--loss linear|soft_l1|huber|cauchy]
    python -m maizedem.calibrate --start SET.toml [--skin-yield-strains 0.045,0.022] [--try P:GROUP=K,...[,skin_yield_strain=E][,skin_hardening=H]]
                                 [--internodes ...]
    python -m maizedem.calibrate --ec-only [--ear-body-restitution]
    python -m maizedem.calibrate --ed-only

Why a calibration: the reference set (Tables 5.4, 5.5) was calibrated by the thesis for its
own particles (IN-4 skin d_p 1.4 mm). The coarse skin ring is thicker (20 spheres, 2.5 mm at
IN-4), so its ring bending stiffness (∝ E t³) and its crushed-layer thickness differ and the
reference set gives 3–10× the measured forces at the default resolution.

What is fitted, per internode p: factors k on the reference values (E_B and the strengths of
a bond class scaled together, so the failure strain of the thesis stays, except where said):
  skin_transversal  — E_B, S_T, S_S of the P41–P42 bonds (ring bending: SC, LC)
  skin_longitudinal — E_B, S_T, S_S of the P41–P41/P42–P42 bonds (TB)
  skin_longitudinal_stiffness — E_B alone of those bonds (moves their failure strain: TB
                      peak vs its displacement and the work)
  core              — E_B, S_T of core and skin–core bonds, E_P of core particles (Section A;
                      Section B too with the pith)
  core_particles    — E_P of the core (pith) particles alone, on top of `core` (the same
                      sections): the Hertz contacts of the compacted core, which carry the
                      end of SC (κ → 0.75) once the core bonds have broken (6.2, Table 6.1),
                      apart from the core bonds that carry LC, TB and the start of SC
  skin_particles    — E_P of the skin particles (Hertz contacts of the crushed skin)
  skin_geometry_contact — Section A: E*, G* of the skin particles' contacts with the steel
                      tools, plates and supports, times k (`modulus_scale` of that pair; k = 1:
                      from the skin E_P). Tool indentation vs crushed-skin compaction: a soft
                      E_P keeps the SC end force down but puts mm of contact compliance under
                      the TB tool (docs/calibration.md); bounds 0.5 <= k <= 400
and, plant-wide, the ear–sheet restitution per sheet (EC) and the shank–ear tensile strength
(ED, at the shank E_B of 7.2; `--ed-only` refits it alone). Metrics: SC F(κ = 0.75) and work,
LC F_max, F_constant and work, TB F_max, F_ultimate, DoP (Eq. 4.20) and work, DC work.

`--start SET.toml` starts from a fitted set (its factors are the first point, the
sensitivities are taken there, its EC and ED results are kept) instead of the reference
set; the commands that made the start set are stored as `previous_commands`.
`--internodes` fits only those internodes (needs `--start`; the others' tables are copied
from the start set verbatim). `--neighbour-starts` (with `--start`) first runs each fitted internode also at its
same-section neighbours' factors and starts from the best of these points (`best_point`: most
metrics, then most within 30 %, within 15 %, then least squared log error), which is then its
`factors_start`. `--tool-contact-at-reference` (with `--start`) starts the fitted Section A
internodes with skin_geometry_contact = 1 / skin_particles (the skin–tool contacts at Table
5.4's E_P) and keeps the start set's own point as a candidate for the stored one (labelled
start_set; if it wins, the internode's tables are copied verbatim). `--start-at P:GROUP=K,...`
(with `--start`, repeatable) starts internode P's fit with those group factors, its other groups
from the start set, again with the start set's point as a candidate. Whenever an internode is
stored at the start set's own factors, its tables are copied verbatim. `--pith` models the Section B pith (data/plant.toml [structure.section_B_pith];
not the thesis's model): every run gets `pith=1`, Section B fits the core group too (starting
from the geometric mean of the start set's Section A core factors where the start set has no
Section B core), and the set says `[model] section_b_pith = true`. A start set with the pith
implies `--pith`.

`--skin-yield-strains E1,E2,...` (with `--start`; instead of steps 2-4 below) adds the plastic
hinge the thesis names as missing (7.3: the V-shaped collapse zone of TB and CB): each fitted
internode is run at its start factors with its skin_longitudinal bonds elastic–plastic
(bond/plasticity.rs, no hardening) at each yield strain ε_y (σ_y = ε_y E_B), and stores the
best (`best_point`) of these points and its start point. The set writes `plastic = {...}` in
the internode's skin_longitudinal table and `skin_yield_strain` in `[fit.IN-p]`; a later
`--start` fit keeps each internode's yield strain and fits the factors around it.
`--try P:GROUP=K,...[,skin_yield_strain=E][,skin_hardening=H]` (with `--start`, repeatable) adds
one more such candidate for internode P: its start point with those factors (and yield strain,
and the hinge's plastic modulus H x E_B: H < 0 softens, written as `skin_hardening`) changed,
e.g. a probed point the linearised fit does not reach; with either option there is no fit
step, and each tried text is written as `tried` in `[fit.IN-p]`.

How (a chord / fixed-Jacobian Gauss–Newton on logarithms):
 1. baseline: SC, LC, TB (every internode) and DC (IN-1, IN-10, the measured ones) with the
    reference set (or the `--start` set);
 2. sensitivities d ln(metric) / d ln(k) from one run per group with k halved, on IN-4 for
    Section A and IN-8 for Section B (the homogeneity check Σ_j S_j ≈ 1 is printed: scaling
    every modulus and strength together scales every force and work);
 3. per internode, scipy.optimize.least_squares on r = ln(model) − ln(measured) with the
    log-linear model, bounds 0.02 ≤ k ≤ 5 and a weak pull (0.05) towards the reference;
    `--loss` picks scipy's loss (default linear; the robust ones turn at a 15 % residual, so
    a metric out of the model's reach stops pulling the others);
 4. the fitted factors are run for real (the same experiments); the realised residuals are
    the ones stored; the next iteration linearises around the realised point, with the
    sensitivities of each internode updated by Broyden's rank-one secant rule from its
    realised steps, and moves each ln k by at most 2 (trust region).
EC: scipy.optimize.least_squares over the restitution of each sheet with real runs (both
orientations share one value per sheet, so one residual of the two can stay). `--ec-only`
refits just these two values and rewrites their tables of the set in place (each table keeps
its residuals and the command); a later `--start` fit carries them over.
`--ear-body-restitution` fits EC and ED with the ear's restitution as one body (the ear's
spheres engage one after another when it lands on its side, and E.6, set for one Hertz
contact, damps that curve more: CR radial < axial at one e; ours, not the thesis's model)
and writes `[model] ear_body_restitution = true`; a start set with it, or the rewritten set
of `--ec-only` / `--ed-only`, implies it.

Every run is cached in out/calibration/runs.json (by scenario and overrides, for one FMU
build), so an interrupted calibration resumes. Nothing physical is computed here: every number comes from
an FMU run; this package only fits factors.
"""

# The modules: `config` (the constants, the options `Config`, the run's `State`), `runs` (group
# factors → overrides, the runs of a point, the cache, the sensitivities), `fit` (the fit step,
# the stored point, the start and candidate points, EC and ED), `setfile` (reading a start set,
# writing the fitted one) and `cli` (the command line, `main`). No module global changes: the
# options travel as a frozen `Config`, what a run learns as a `State`.

from .cli import main

__all__ = ["main"]
