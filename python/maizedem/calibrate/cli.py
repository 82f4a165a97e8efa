"""The command line of the calibration (`python -m maizedem.calibrate`, options in the
package's docstring): parses the options into a `Config`, then runs the steps of the fit."""

import argparse
import hashlib
import math
import pathlib
import sys

from .. import fmu, sweep
from .config import LOSSES, OUT_TOML, SENSITIVITY_INTERNODE, SET_NAME, Config, State, groups, section
from .fit import (best_point, broyden, candidate_points, ear_suffix, fit_ec, fit_ed, fit_internode, neighbour_starts,
                  point_score, start_at, tool_contact_at_reference)
from .runs import Cache, collect, homogeneity, measured_point, point_runs, run_all, sensitivities, sensitivity_runs
from .setfile import (point_names, previous_fit, rewrite_ec, rewrite_ed, start_fit_values, start_model_switch,
                      start_has_pith, start_sensitivities, write_set)


def main(argv=None):
    # the package's docstring: what is fitted, how, and every option
    ap = argparse.ArgumentParser(prog="python -m maizedem.calibrate", description=sys.modules[__package__].__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=None)
    sweep.add_arguments(ap)
    ap.add_argument("--iterations", type=int, default=2, help="realised fit iterations after the first linearisation")
    ap.add_argument("--resolution", default="coarse")
    ap.add_argument("--cache", default=str(fmu.REPO / "out" / "calibration" / "runs.json"))
    ap.add_argument("--start", default=None, help="a fitted set (TOML) to start from instead of the reference set; "
                    "its EC and ED results are kept")
    ap.add_argument("--pith", action="store_true", help="model the Section B pith (ours, not the thesis); implied by a start set with it")
    ap.add_argument("--ear-body-restitution", action="store_true", help="fit EC and ED with the ear's restitution as one "
                    "body (ours, not the thesis: the set's [model] ear_body_restitution); implied by a start set, or with "
                    "--ec-only / --ed-only by the rewritten set, with it")
    ap.add_argument("--internodes", default=None, help="fit only these (e.g. 6,7,8,9,10); the others keep the start set's factors")
    ap.add_argument("--neighbour-starts", action="store_true", help="with --start: each fitted internode also tries "
                    "its same-section neighbours' factors and starts from the best of them")
    ap.add_argument("--tool-contact-at-reference", action="store_true", help="with --start: the fitted Section A "
                    "internodes start with skin_geometry_contact = 1 / skin_particles (the skin–tool contacts at "
                    "Table 5.4's E_P, the skin's own contacts at the fitted one)")
    ap.add_argument("--start-at", action="append", default=[], metavar="P:GROUP=K,...",
                    help="with --start: internode P's fit starts at these group factors (its other groups from the "
                    "start set); the start set's own point stays a candidate; repeat per internode")
    ap.add_argument("--loss", choices=LOSSES, default="linear", help="loss of the least-squares step (scipy's; "
                    "the robust ones turn at a 15 %% residual, LOSS_SCALE): cauchy lets a metric the model cannot reach go")
    ap.add_argument("--skin-yield-strains", default=None, metavar="E1,E2,...",
                    help="with --start, instead of the fit step: each fitted internode is run at its start factors with "
                    "elastic-plastic skin_longitudinal bonds at each yield strain (sigma_y = eps_y E_B) and stores the best "
                    "(best_point) of these and its start point")
    ap.add_argument("--try", dest="try_points", action="append", default=[], metavar="P:GROUP=K,...",
                    help="with --start, instead of the fit step: also run internode P at these group factors (the others "
                    "from the start set; skin_yield_strain=E sets its yield strain, 0 elastic; skin_hardening=H its plastic "
                    "modulus / E_B, < 0 softens) as a candidate for its "
                    "stored point; repeatable, also per internode; combines with --skin-yield-strains")
    ap.add_argument("--seeds", default="0", metavar="K,K,...", help="run every realised point at these seeds and fit "
                    "the mean of their features (the sensitivities at the first seed only); default 0")
    ap.add_argument("--start-sensitivities", action="store_true", help="with --start: no sensitivity runs; the start "
                    "set's [fit.sensitivity.*] tables are the first linearisation (a group they lack stays at its start value)")
    ap.add_argument("--ec-only", action="store_true", help="refit only the ear-sheet restitutions (EC) and rewrite those "
                    "tables of data/parameters/calibrated-coarse.toml in place")
    ap.add_argument("--ed-only", action="store_true", help="refit only the shank-ear tensile strength (ED; shank E_B of "
                    "7.2) and rewrite the shank tables of data/parameters/calibrated-coarse.toml in place")
    args = ap.parse_args(argv)
    workers = sweep.workers_of(args)
    if args.ec_only and args.ed_only:
        raise SystemExit("--ec-only and --ed-only: one at a time (each rewrites its own tables)")
    try:
        seeds = tuple(int(v) for v in args.seeds.split(","))
    except ValueError:
        raise SystemExit(f"--seeds {args.seeds}: give seeds, e.g. 0,1,2") from None
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise SystemExit(f"--seeds {args.seeds}: distinct non-negative seeds")
    if args.start_sensitivities and not args.start:
        raise SystemExit("--start-sensitivities needs --start (the set whose sensitivity tables are used)")
    in_place = args.ec_only or args.ed_only
    cfg = Config(
        pith=args.pith or bool(args.start and start_has_pith(args.start)),
        ear_body=args.ear_body_restitution or bool(args.start and start_model_switch(args.start, "ear_body_restitution"))
        or bool(in_place and start_model_switch(OUT_TOML, "ear_body_restitution")),
        seeds=seeds, loss=args.loss, out_toml=OUT_TOML)
    state = State()
    if args.internodes and not args.start:
        raise SystemExit("--internodes needs --start (the set the other internodes keep)")
    if args.neighbour_starts and not args.start:
        raise SystemExit("--neighbour-starts needs --start (the neighbours' factors come from it)")
    if args.tool_contact_at_reference and not args.start:
        raise SystemExit("--tool-contact-at-reference needs --start (its skin_particles factors)")
    if args.start_at and not args.start:
        raise SystemExit("--start-at needs --start (the set the other groups and internodes come from)")
    if args.neighbour_starts and (args.tool_contact_at_reference or args.start_at):
        raise SystemExit("--neighbour-starts with --tool-contact-at-reference or --start-at: choose one start rule")
    yield_grid = []
    if args.skin_yield_strains:
        try:
            yield_grid = [float(v) for v in args.skin_yield_strains.split(",")]
        except ValueError:
            raise SystemExit(f"--skin-yield-strains {args.skin_yield_strains}: give yield strains, e.g. 0.045,0.03")
        if not all(0.0 < v < 1.0 for v in yield_grid) or len(set(yield_grid)) != len(yield_grid):
            raise SystemExit(f"--skin-yield-strains {args.skin_yield_strains}: distinct strains between 0 and 1")
    no_fit = bool(yield_grid or args.try_points)
    if no_fit:
        what = "--skin-yield-strains" if yield_grid else "--try"
        if not args.start:
            raise SystemExit(f"{what} needs --start (the factors the candidates are run at)")
        if args.neighbour_starts or args.tool_contact_at_reference or args.start_at:
            raise SystemExit(f"{what} is a step of its own (no fit): without --neighbour-starts, "
                             "--tool-contact-at-reference or --start-at")
    fitted = sorted({int(v.strip().removeprefix("IN-")) for v in args.internodes.split(",")}) if args.internodes else list(range(1, 11))
    if not set(fitted) <= set(range(1, 11)):
        raise SystemExit(f"--internodes {args.internodes}: internodes are 1…10")
    shown = [a for a in (argv if argv is not None else sys.argv[1:])]
    for opt in ("--fmu", "--cache"):  # machine-local paths: not part of the reproducing command
        while opt in shown:
            i = shown.index(opt)
            del shown[i:i + 2]
    command = "python -m maizedem.calibrate" + "".join(f" {a}" for a in shown)
    cache_path = pathlib.Path(args.cache)
    cache_path.parent.mkdir(parents=True, exist_ok=True)
    path = pathlib.Path(args.fmu) if args.fmu else fmu.build()
    cache = Cache(cache_path, hashlib.sha256(path.read_bytes()).hexdigest())
    if args.ec_only:
        rewrite_ec(cfg.out_toml, fit_ec(cfg, path, workers, cache), command, ear_body=cfg.ear_body)
        return 0
    if args.ed_only and cfg.ear_body and not start_model_switch(cfg.out_toml, "ear_body_restitution"):
        raise SystemExit(f"--ed-only --ear-body-restitution: {cfg.out_toml} does not say ear_body_restitution; "
                         "refit EC first (--ec-only --ear-body-restitution), rebuild the FMU, then --ed-only")
    if args.ed_only:  # the shipped set's EC restitution is in the FMU's calibrated-coarse
        rewrite_ed(cfg.out_toml, fit_ed(path, cache, spec_ed=f"ED?set={SET_NAME}"), command)
        return 0
    internodes = list(range(1, 11))
    if args.start:
        x_start, ec, ed, chain = previous_fit(cfg, args.start)
        x_set = x_start  # the start set's own factors
        state.yield_strain.update(start_fit_values(args.start, "skin_yield_strain"))
        state.skin_hardening.update(start_fit_values(args.start, "skin_hardening"))
        if args.tool_contact_at_reference:
            x_start = tool_contact_at_reference(cfg, x_start, fitted)
        x_start = start_at(cfg, state, x_start, args.start_at, fitted)
        cands = candidate_points(cfg, state, x_start, yield_grid, args.try_points, fitted) if no_fit else {}
    else:
        x_start, chain = {p: [0.0] * len(groups(cfg, section(p))) for p in internodes}, []

    def as_factors(p, x):
        return {g: math.exp(v) for g, v in zip(groups(cfg, section(p)), x)} if any(x) else {}

    def realise(p, x):
        return point_runs(cfg, state, p, as_factors(p, x), args.resolution)

    print(f"1. baseline ({'the start set ' + args.start if args.start else 'reference set'})", flush=True)
    run_all(path, workers, cache, [r for p in fitted for r in realise(p, x_start[p])])
    sections = {section(p) for p in fitted}
    if no_fit or args.start_sensitivities:  # no sensitivity runs: the start set's tables
        sens = {}
    else:
        print("2. sensitivities", flush=True)
        centers = {sec: as_factors(p, x_start[p]) for sec, p in SENSITIVITY_INTERNODE.items() if sec in sections}
        run_all(path, workers, cache, sensitivity_runs(cfg, state, centers, args.resolution))
        sens = sensitivities(cfg, state, cache, args.resolution, centers)
    if args.start:  # the sections not refitted keep their tables
        for sec, table in start_sensitivities(args.start).items():
            sens.setdefault(sec, table)
    for sec, table in sens.items():
        for key, row in sorted(table.items()):
            print(f"  {sec} {key[0]} {key[1]}: " + ", ".join(f"{g} {v:+.3f}" for g, v in row.items()) + f"  (sum {homogeneity(row):.3f})")
    if args.start:
        print("3. EC restitution and ED strength: carried over from the start set", flush=True)
    else:
        print("3. EC restitution", flush=True)
        ec = fit_ec(cfg, path, workers, cache)
        print("3b. ED shank-ear tensile strength", flush=True)
        ed = fit_ed(path, cache, spec_ed="ED?set=reference" + ear_suffix(cfg), extra=f"interaction.ear.steel.restitution={ec['steel']['restitution']:.9g}" if "steel" in ec else "")

    # history[p] = [(x, {key: (simulated, measured)})], the first at the start (reference) set
    # (only the fitted internodes: the others' tables are copied from the start set)
    history = {p: [(x_start[p], measured_point(p, collect(cache, realise(p, x_start[p]))))] for p in fitted}
    if args.neighbour_starts:
        print("3c. neighbour starts", flush=True)
        tries = {p: neighbour_starts(p, x_start) for p in fitted}
        run_all(path, workers, cache, [r for p in fitted for _, x in tries[p] for r in realise(p, x)])
        for p in fitted:
            points = [history[p][0]] + [(x, measured_point(p, collect(cache, realise(p, x)))) for _, x in tries[p]]
            chosen = best_point(points)
            names = ["own"] + [f"IN-{q}" for q, _ in tries[p]]
            print(f"  IN-{p}: " + ", ".join(f"{n} {point_score(h)}" for n, h in zip(names, points))
                  + f" -> starts from {names[points.index(chosen)]}", flush=True)
            history[p][0] = chosen
            state.start_from[p] = f"{names[points.index(chosen)]} (--neighbour-starts: " + ", ".join(
                f"{n} {point_score(h)}" for n, h in zip(names, points)) + ")"
    own_first = []
    if args.tool_contact_at_reference or args.start_at:
        # the start set's own point stays a candidate for the stored point (a changed start
        # must not lose what the set had): first in each history, named start_set
        own_first = [p for p in fitted if x_start[p] != x_set[p]]
        print("3d. the start set's own points (candidates)", flush=True)
        run_all(path, workers, cache, [r for p in own_first for r in realise(p, x_set[p])])
        for p in own_first:
            history[p].insert(0, (x_set[p], measured_point(p, collect(cache, realise(p, x_set[p])))))
    candidates = {}  # p → names of the points after its start (the no-fit candidate step)
    if no_fit:
        print("3e. candidates at the start: " + ", ".join(f"IN-{p} " + "/".join(c[0] for c in cs) for p, cs in cands.items() if cs), flush=True)
        run_all(path, workers, cache, [r for p in fitted for _, x, v, h in cands[p]
                                         for r in point_runs(cfg, state, p, as_factors(p, x), args.resolution, yield_strain=v, hardening=h)])
        for p in fitted:
            start_plastic = (state.yield_strain.get(p), state.skin_hardening.get(p))
            plastic = [start_plastic]  # (ε, h) of each point of the history
            for _, x, v, h in cands[p]:
                runs_x = point_runs(cfg, state, p, as_factors(p, x), args.resolution, yield_strain=v, hardening=h)
                history[p].append((x, measured_point(p, collect(cache, runs_x))))
                plastic.append((start_plastic[0] if v is None else v, start_plastic[1] if h is None else h))
            candidates[p] = [c[0] for c in cands[p]]
            chosen = history[p].index(best_point(history[p]))
            start_name = "start (elastic)" if not start_plastic[0] else (
                f"start (yield {start_plastic[0]:g}" + (f", hardening {start_plastic[1]:g})" if start_plastic[1] else ")"))
            print(f"  IN-{p}: " + ", ".join(f"{n} {point_score(h)}" for n, h in zip([start_name] + candidates[p], history[p])), flush=True)
            eps, h = plastic[chosen]
            state.yield_strain.pop(p, None)
            state.skin_hardening.pop(p, None)
            if eps:
                state.yield_strain[p] = eps
                if h:
                    state.skin_hardening[p] = h
    local = {p: sens[section(p)] for p in fitted} if not no_fit else {}  # per internode, Broyden-updated
    for it in range(args.iterations + 1 if not no_fit else 0):
        print(f"4.{it} fit and realise", flush=True)
        new = {p: fit_internode(cfg, p, history[p][-1][1], history[p][-1][0], local[p]) for p in fitted}
        run_all(path, workers, cache, [r for p in fitted for r in realise(p, new[p])])
        for p in fitted:
            history[p].append((new[p], measured_point(p, collect(cache, realise(p, new[p])))))
            local[p] = broyden(cfg, local[p], p, history[p][-2], history[p][-1])
        errs = [abs(s / m - 1) for p in fitted for (s, m) in history[p][-1][1].values()]
        print(f"  iteration {it}: {len(errs)} metrics, {sum(e <= 0.15 for e in errs)} within 15 %, "
              f"{sum(e <= 0.30 for e in errs)} within 30 %", flush=True)
    # The stored point of each internode: the realised iterate that `best_point` ranks first
    # (most metrics: a run that ends early drops a metric, which must not pass for a better
    # fit; then most within 30 %, 15 %, then the error sum); a start set is itself a
    # candidate, the reference set is not.
    first = 0 if args.start else 1
    best = {p: best_point(history[p][first:]) for p in fitted}
    factors = {p: dict(zip(groups(cfg, section(p)), best[p][0] if p in best else x_start[p])) for p in internodes}
    kept = (pathlib.Path(args.start).read_text(), [p for p in internodes if p not in fitted]) if args.start else None
    first_tag = "start" if args.start else "reference"
    # stored at the start set's own factors: its tables as they are (not re-derived at 6 digits)
    verbatim = [p for p in fitted if best[p][0] == x_set[p]] if args.start else []
    for p in fitted:
        k = next(i for i, h in enumerate(history[p]) if h is best[p])
        print(f"  IN-{p}: stored {point_names(len(history[p]), first_tag, p in own_first, candidates.get(p, ()))[k]} ({point_score(best[p])})", flush=True)
    write_set(cfg, state, factors, ec, ed, sens, history, command, best, first_tag, chain, kept, own_first, verbatim, candidates)
    return 0
