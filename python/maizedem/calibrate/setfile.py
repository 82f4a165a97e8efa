"""The parameter set a calibration reads and writes (data/parameters/calibrated-coarse.toml):
what a start set gives back (its factors, EC and ED results, hinges, sensitivities and
commands), the TOML of its tables, the in-place rewrites of `--ec-only` / `--ed-only`, and
`write_set`, which writes the whole fitted set."""

import datetime
import json
import math
import tomllib

from .. import measured, validate
from .config import (DC_INTERNODES, EXPERIMENTS, BOUNDS, GROUP_BOUNDS, LOSS_SCALE, PERTURBATION, PULL, REF, SECTION_A, SENSITIVITY_INTERNODE,
                     SET_NAME, bond_ref, groups, section)
from .fit import ED_SHANK_SOURCE
from .runs import entries, homogeneity


def start_has_pith(path):
    """Whether a fitted set models the Section B pith (`[model] section_b_pith`)."""
    return start_model_switch(path, "section_b_pith")


def start_model_switch(path, key):
    """Whether a fitted set switches `[model] key` on."""
    with open(path, "rb") as f:
        return bool(tomllib.load(f).get("model", {}).get(key, False))


def model_lines(pith, ear_body):
    """The [model] table of the switches that are on (none: no table)."""
    if not (pith or ear_body):
        return []
    what = ([("the Section B pith of data/plant.toml [structure.section_B_pith]", "--pith")] if pith else []) + \
        ([("the ear's restitution as one body (core ClumpRestitution::Body)", "--ear-body-restitution")] if ear_body else [])
    lines = ["[model]", f'source = "ours, not the thesis: {"; ".join(w for w, _ in what)} (python -m maizedem.calibrate '
             + " ".join(o for _, o in what) + ')"']
    return lines + (["section_b_pith = true"] if pith else []) + (["ear_body_restitution = true"] if ear_body else []) + [""]


def start_fit_values(path, key):
    """{p: value} of `[fit.IN-p] key` in a fitted set, for the internodes that have it:
    key "skin_yield_strain" → ε_y of the elastic–plastic skins, "skin_hardening" → h of the
    hinges that harden or soften."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    return {p: t["fit"][f"IN-{p}"][key] for p in range(1, 11) if key in t.get("fit", {}).get(f"IN-{p}", {})}


def previous_fit(cfg, path):
    """A fitted set to start from (`--start`): ln k per internode for the groups (0 for a group
    it did not fit; a Section B core it did not fit starts at the geometric mean of its Section A
    core factors), its EC restitutions and its ED result, so neither is fitted again."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    x = {}
    core_a = [math.log(t["fit"][f"IN-{p}"]["factors"]["core"]) for p in SECTION_A if "core" in t["fit"][f"IN-{p}"]["factors"]]
    for p in range(1, 11):
        k = t["fit"][f"IN-{p}"]["factors"]
        x[p] = [math.log(k[g]) if g in k else (sum(core_a) / len(core_a) if g == "core" and core_a else 0.0)
                for g in groups(cfg, section(p))]
    ec = {sheet: {k: v for k, v in t["interaction"][key].items() if k in ("restitution", "residuals_pct", "command")}
          for sheet, key in (("steel", "ear_steel"), ("polyethylene", "ear_polyethylene")) if key in t["interaction"]}
    sh = t["bond_class"]["shank_ear"]
    if "fit_note" in sh:  # kept Table 5.5: carry the scan over
        runs = json.loads(sh["fit_note"].split("= ", 1)[1].split("]]", 1)[0] + "]]")
        ed = {"tensile_strength": sh["tensile_strength"], "kept_reference": True, "runs": runs}
    elif "secant_runs" in sh:  # fitted (fit_ed): carried over with its own command
        ed = {"tensile_strength": sh["tensile_strength"], "shank_modulus": t["bond_class"]["shank"]["youngs_modulus"],
              "force": sh["detachment_force_N"], "runs": sh["secant_runs"], "command": sh["command"]}
    else:
        ed = None
    chain = t["fit"].get("previous_commands", []) + [t["fit"]["command"]]
    return x, ec, ed, chain


def start_sensitivities(path):
    """The [fit.sensitivity.*] tables of a fitted set, {section: {(e, q, None): {group: S}}}:
    a fit of some sections keeps the others' tables in the set it writes."""
    with open(path, "rb") as f:
        t = tomllib.load(f)
    unit = {(e, q): u for e, q, u in measured.metrics_table()}  # the file names a row without its unit

    def key(name):
        e, q = name.split(".", 1)
        return (e, q, unit.get((e, q)))
    return {sec: {key(name): {g: v for g, v in row.items() if g != "sum"} for name, row in table.items()}
            for sec, table in t.get("fit", {}).get("sensitivity", {}).items()}


def toml_float(v):
    """6 significant digits, always a TOML float (1.0, not the integer 1)."""
    t = f"{v:.6g}"
    return t if any(c in t for c in ".en") else t + ".0"


def fmt(v):
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, float):
        return toml_float(v) if math.isfinite(v) else '"inf"'
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


EC_TABLES = (("steel", "ear_steel"), ("polyethylene", "ear_polyethylene"))


def ec_table(sheet, key, fit):
    """The TOML lines of one fitted ear–sheet interaction."""
    lines = [f"[interaction.{key}]",
             f'source = "fitted: EC bounce heights on {sheet}, axial and radial (4.2.6), scipy least_squares"',
             f"restitution = {fit['restitution']:.4f}", "static_friction = 0.9", "rolling_friction = 0.01"]
    if "residuals_pct" in fit:
        lines.append("residuals_pct = { " + ", ".join(f"{o} = {v:+.2f}" for o, v in fit["residuals_pct"].items()) + " }")
    if "command" in fit:
        lines.append(f"command = {fmt(fit['command'])}")
    return lines


def rewrite_ec(path, ec, command, ear_body=False):
    """Replace the [interaction.ear_*] tables of a fitted set in place (`--ec-only`): the
    rest of the set, its fit and its header stay as they are; with `ear_body` (fitted as
    one body) its [model] table also switches `ear_body_restitution` on."""
    text = path.read_text()
    if ear_body:
        parsed = tomllib.loads(text)
        model = parsed.get("model", {})
        lines = model_lines(model.get("section_b_pith", False), True)
        # The rest of the set stays, and with it how its mesh contacts were counted.
        if model.get("mesh_contacts_per_triangle"):
            lines[-1:-1] = ["mesh_contacts_per_triangle = true"] + \
                ([f"mesh_contacts_note = {fmt(model['mesh_contacts_note'])}"] if "mesh_contacts_note" in model else [])
        if "model" in parsed:
            text = replace_tables(text, ["model"], lines)
        else:
            text = text.replace("[interaction.ear_steel]", "\n".join(lines) + "\n[interaction.ear_steel]", 1)
    for sheet, key in EC_TABLES:
        text = replace_tables(text, [f"interaction.{key}"], ec_table(sheet, key, dict(ec[sheet], command=command)) + [""])
    path.write_text(text)
    print(f"rewrote the EC tables of {path}")


def toml_tables(text, name):
    """The text of table [name] and its sub-tables [name.*], in file order (each ending in a
    blank line): how a partial fit carries an internode it did not fit over verbatim."""
    out, keep = [], False
    for line in text.splitlines():
        if line.startswith("["):
            header = line.strip().strip("[]")
            keep = header == name or header.startswith(name + ".")
        if keep:
            out.append(line)
    return out


def plastic_line(state, p, e_b):
    """The `plastic = {...}` line of internode p's skin_longitudinal table at
    state.yield_strain[p] (and state.skin_hardening[p])."""
    h = state.skin_hardening.get(p, 0.0)
    return (f"plastic = {{ yield_stress = {toml_float(state.yield_strain[p] * e_b)}, hardening_modulus = {toml_float(h * e_b)} }}  "
            f"# ours (7.3: the missing plastic hinge): yield strain {state.yield_strain[p]:g} x E_B, "
            + validate.hardening_words(h))


def with_yield(state, block, p, start_text):
    """Internode p's tables as the start set wrote them (`block`, lines), its skin_longitudinal
    `plastic` line replaced by the one of state.yield_strain[p] (or dropped: elastic)."""
    start = tomllib.loads(start_text)
    fit = start.get("fit", {}).get(f"IN-{p}", {})
    if (fit.get("skin_yield_strain"), fit.get("skin_hardening")) == (state.yield_strain.get(p), state.skin_hardening.get(p)):
        return list(block)  # the start set's own hinge: its line as written (not re-derived at 6 digits)
    e_b = start["internode"][f"IN-{p}"]["skin_longitudinal"]["youngs_modulus"]
    out, inside = [], False

    def close_table():  # the plastic line goes last in the skin_longitudinal table
        if inside and p in state.yield_strain:
            while out and not out[-1].strip():
                out.pop()
            out.extend([plastic_line(state, p, e_b), ""])

    for line in block + ["["]:  # a sentinel header closes the last table
        if line.startswith("["):
            close_table()
            inside = line.strip() == f"[internode.IN-{p}.skin_longitudinal]"
        if not (inside and line.startswith("plastic")):
            out.append(line)
    return out[:-1]


def point_names(n, first_tag, own_first, candidates=()):
    """Names of the n points of an internode's history: [start_set,] first_tag, [candidates,]
    iteration_0, … (`own_first`: the history begins with the start set's own point;
    `candidates`: the names of the no-fit step's points, `candidate_points`)."""
    head = ["start_set", first_tag] if own_first else [first_tag]
    return (head + list(candidates) + [f"iteration_{k}" for k in range(n)])[:n]


def write_set(cfg, state, factors, ec, ed, sens, history, command, best, first_tag="reference", chain=(), kept=None, own_first=(),
              verbatim=(), candidates=None):
    """calibrated-coarse.toml: the reference set with per-internode values and the fit.
    `kept` = (start set text, internodes not fitted): their [internode.IN-p] and [fit.IN-p]
    tables are copied from the start set as they are (re-deriving them from factors read
    back at 6 digits moved IN-9's E_B in the 6th digit and its SC force by 2 %). The histories of
    the internodes in `own_first` begin with the start set's own point (`point_names`); those in
    `verbatim` are stored there, so their [internode.IN-p] tables are copied too."""
    ref_text = (measured.DATA / "parameters" / "reference.toml").read_text()
    _, _, body = ref_text.partition("\nschema_version = 1\n")
    body = without_table(body, "fit")  # the reference's own declaration (fitted on nothing); this set writes its own
    lines = [
        f"# maizedem — parameter set CALIBRATED FOR THE COARSE (default) RESOLUTION; generated by",
        f"# `{command}` on {datetime.date.today()} — do not edit by hand, rerun the command.",
        HEADER_KEPT,
        "# (Tables 5.4, 5.5), copied below unchanged. Factors and residuals are in [fit].",
        "",
        "schema_version = 1",
    ]
    body = body.replace('name = "reference"', f'name = "{SET_NAME}"', 1)
    body = body.replace('title = "Reference model parameters, Kovacs 2019"',
                        'title = "Reference parameters refitted for the coarse resolution (python -m maizedem.calibrate)"', 1)
    body = body.replace('resolution = "thesis (Table 5.1)"', 'resolution = "coarse (the default: skin rings 20 / 12)"', 1)
    if ed and ed.get("kept_reference"):
        sec = body.index("[bond_class.shank_ear]")
        end = body.index("\n[", sec + 1)
        body = body[:end] + (f"\nfit_note = \"not refitted: no S_T gave the ED detachment force 457.3 N within 30 % "
                             f"(secant runs [S_T MPa, F N] = {ed['runs']}: the deck either breaks the wedged bond by bending "
                             f"or lets the ear slip and stretch the shank, nothing between); Table 5.5 kept\"") + body[end:]
    elif ed:
        body = replace_tables(body, ["bond_class.shank", "bond_class.shank_ear"], ed_tables(ed, ed.get("command", command)))
    lines.append(body.rstrip())
    lines.append("")
    lines += model_lines(cfg.pith, cfg.ear_body)
    for sheet, key in EC_TABLES:
        if sheet in ec:
            lines += ec_table(sheet, key, ec[sheet]) + [""]
    start_text, not_fitted = kept or ("", ())
    for p in sorted(factors):
        if p in not_fitted:
            lines += toml_tables(start_text, f"internode.IN-{p}")
            continue
        if p in verbatim:  # the start set's text, with this fit's yield strain
            lines += with_yield(state, toml_tables(start_text, f"internode.IN-{p}"), p, start_text)
            continue
        k = {g: math.exp(x) for g, x in factors[p].items()}
        values = entries(state, p, k)  # the same rule as the fitting runs
        e_skin = k.get("skin_particles", 1.0) * REF["material"]["stalk_skin"]["youngs_modulus"]
        lines += [f"[internode.IN-{p}]", f'source = "fitted (python -m maizedem.calibrate); factors in [fit.IN-{p}]"',
                  f"skin_particle_youngs_modulus = {e_skin:.6g}"]
        if f"material.core.IN-{p}.youngs_modulus" in values:  # groups core x core_particles
            lines.append(f"core_particle_youngs_modulus = {values[f'material.core.IN-{p}.youngs_modulus']:.6g}")
        if "skin_geometry_contact" in k:
            lines.append(f"skin_geometry_modulus_scale = {k['skin_geometry_contact']:.6g}")
        lines.append("")
        for cls, g in (("skin_longitudinal", "skin_longitudinal"), ("skin_transversal", "skin_transversal"),
                       ("core", "core"), ("skin_core", "core")):
            if g not in k:
                continue
            r = bond_ref(cls)
            lines.append(f"[internode.IN-{p}.{cls}]")
            extra = (f", E_B also x {k['skin_longitudinal_stiffness']:.4f} (group skin_longitudinal_stiffness)"
                     if cls == "skin_longitudinal" and "skin_longitudinal_stiffness" in k else "")
            lines.append(f'source = "reference [bond_class.{cls}] with E_B and strengths x {k[g]:.4f} (group {g}){extra}"')
            for f in ("youngs_modulus", "tensile_strength", "shear_strength", "compressive_strength"):
                lines.append(f"{f} = {fmt(values.get(f'bond_class.{cls}.IN-{p}.{f}', r[f]))}")
            for f in ("poisson_ratio", "strength_cov", "radius_multiplier"):
                lines.append(f"{f} = {fmt(r[f])}")
            if cls == "skin_longitudinal" and p in state.yield_strain:
                lines.append(plastic_line(state, p, values.get(f"bond_class.{cls}.IN-{p}.youngs_modulus", r["youngs_modulus"])))
            lines.append("")
    lines += ["[fit]", f"command = {fmt(command)}"]
    if chain:  # a warm start: the commands that made the start set, oldest first
        lines += [f"previous_commands = {fmt(list(chain))}",
                  'previous_note = "run each command in turn on the set the one before wrote (git history of this file); factors_start per internode is the point this fit started from"']
    if candidates:
        lines.append('step = "no fit step (--skin-yield-strains, --try): each fitted internode ran at its start point and its '
                     'candidates; the stored point is best_point of these (residuals below)"')
    lines += ['method = "chord Gauss-Newton on ln(metric): sensitivities from k = 0.5 runs, scipy.optimize.least_squares per internode"',
              f"perturbation = {PERTURBATION}", f"pull_towards_reference = {PULL}",
              f"loss = {fmt(cfg.loss)}", f"loss_scale = {toml_float(LOSS_SCALE)}",
              f"bounds_k = [{math.exp(BOUNDS[0]):.3g}, {math.exp(BOUNDS[1]):.3g}]",
              "bounds_k_by_group = { " + ", ".join(f"{g} = [{math.exp(a):.3g}, {math.exp(b):.3g}]" for g, (a, b) in GROUP_BOUNDS.items()) + " }",
              "sensitivity_internodes = " + fmt([f"{sec}: IN-{p}" for sec, p in SENSITIVITY_INTERNODE.items()])]
    if len(cfg.seeds) > 1:
        lines.append(f"seeds = {list(cfg.seeds)}")
        lines.append('seeds_note = "every point of this fit ran at these seeds; its residuals are of the mean of the '
                     'features over them (the sensitivities ran at the first seed)"')
    lines += fit_declaration_lines()
    lines.append("")
    for sec, table in sens.items():
        lines.append(f"[fit.sensitivity.{sec}]")
        for (e, q, u), row in sorted(table.items()):
            lines.append(f'"{e}.{q}" = {{ {", ".join(f"{g} = {v:.4f}" for g, v in row.items())}, sum = {homogeneity(row):.4f} }}')
        lines.append("")
    for p in sorted(factors):
        if p in not_fitted:
            lines += toml_tables(start_text, f"fit.IN-{p}")
            continue
        lines.append(f"[fit.IN-{p}]")
        lines.append("factors = { " + ", ".join(f"{g} = {toml_float(math.exp(x))}" for g, x in factors[p].items()) + " }")
        if p in state.yield_strain:
            lines.append(f"skin_yield_strain = {toml_float(state.yield_strain[p])}")
            if p in state.skin_hardening:
                lines.append(f"skin_hardening = {toml_float(state.skin_hardening[p])}")
        if first_tag == "start":  # the point the fit started from (the previous set), to reproduce it
            x0 = history[p][1 if p in own_first else 0][0]
            lines.append("factors_start = { " + ", ".join(f"{g} = {toml_float(math.exp(x))}" for g, x in zip(groups(cfg, section(p)), x0)) + " }")
            if p in state.start_from:
                lines.append(f"start_from = {fmt(state.start_from[p])}")
        if p in state.tried:
            lines.append("tried = { " + ", ".join(f"{n} = {fmt(t)}" for n, t in state.tried[p].items()) + " }")
        for name, (x, h) in zip(point_names(len(history[p]), first_tag, p in own_first, (candidates or {}).get(p, ())), history[p]):
            res = ", ".join(f'"{e}.{q}" = {100 * (s / m - 1):+.1f}' for (e, q, u), (s, m) in sorted(h.items()))
            tag = name + ("_stored" if h is best[p][1] else "")
            lines.append(f"residuals_pct_{tag} = {{ {res} }}")
        lines.append("")
    cfg.out_toml.write_text("\n".join(lines) + "\n")
    print(f"wrote {cfg.out_toml}")


def ed_tables(ed, command):
    """The TOML lines of the fitted [bond_class.shank] and [bond_class.shank_ear] tables: the
    reference tables with the fitted E_B (both) and S_T (shank–ear), the result and the command."""
    pct = 100 * (ed["force"] / measured.MEAS["ED"]["pooled_mean_N"] - 1)
    fitted = {
        "shank": {"source": f"{ED_SHANK_SOURCE}; Table 5.5: nu 0.2; assumption 5 (unbreakable)",
                  "youngs_modulus": ed["shank_modulus"]},
        "shank_ear": {"source": "fitted: S_T to the ED detachment force 457.3 N (4.2.6) by a secant over real ED runs; E_B as the "
                                "shank (7.2; the thesis varies shank and shank-ear E_B as one parameter, Table 5.6); Table 5.5: "
                                "nu 0.2, zeta_T 0.0, Lambda 1.0; assumptions 6, 7",
                      "youngs_modulus": ed["shank_modulus"], "tensile_strength": ed["tensile_strength"]},
    }
    lines = []
    for cls, values in fitted.items():
        lines.append(f"[bond_class.{cls}]")
        lines += [f"{k} = {fmt(values.get(k, v))}" for k, v in bond_ref(cls).items()]
        lines.append("")
    lines[-1:] = [f"detachment_force_N = {ed['force']:.2f}", f"residual_pct = {pct:+.2f}",
                  f"secant_runs = {fmt([[float(a), float(b)] for a, b in ed['runs']])}",
                  'secant_runs_note = "[S_T MPa, recorded detachment force N] of each ED run of the fit"',
                  f"command = {fmt(command)}", ""]
    return lines


def replace_tables(text, names, lines):
    """`text` with the tables `names` (consecutive, in this order) replaced by `lines`."""
    start = text.index(f"[{names[0]}]")
    end = text.index(f"[{names[-1]}]")
    end = text.find("\n[", end + 1)
    end = len(text) if end < 0 else end + 1
    return text[:start] + "\n".join(lines) + "\n" + text[end:].lstrip("\n")


HEADER_KEPT = "# Everything not listed per internode, under [interaction.ear_*] or in the shank tables is the reference set"
HEADER_KEPT_BEFORE_ED = "# Everything not listed per internode or under [interaction.ear_*] is the reference set"


def rewrite_ed(path, ed, command):
    """Replace the shank tables of a fitted set in place (`--ed-only`)."""
    if ed.get("kept_reference"):
        raise SystemExit(f"ED: no shank-ear strength within 30 % (runs {ed['runs']}); {path} left as it is")
    text = path.read_text().replace(HEADER_KEPT_BEFORE_ED, HEADER_KEPT, 1)
    path.write_text(replace_tables(text, ["bond_class.shank", "bond_class.shank_ear"], ed_tables(ed, command)))
    print(f"rewrote the shank tables of {path}")


def fit_declaration_lines():
    """The set's declaration of what it was fitted on (`[fit] fitted_on`, read by
    validate.fit_declaration for the report's roles): every calibration fits SC, LC, TB at
    every internode, DC where it is measured (DC_INTERNODES), and carries or refits EC and ED."""
    dc = ", ".join(map(str, DC_INTERNODES))
    return [f"fitted_on = {fmt(list(EXPERIMENTS) + ['EC', 'ED'])}",
            f"fitted_internodes = {{ DC = [{dc}] }}",
            'fitted_on_source = "python/maizedem/calibrate/config.py EXPERIMENTS (SC, LC, TB, DC at every internode) and '
            'DC_INTERNODES (IN-1, IN-10: the only measured DC works, 4.2.5), calibrate/fit.py fit_ec and fit_ed; '
            'docs/calibration.md What is fitted and Limits (CB is not fitted)"']


def without_table(text, name):
    """`text` without its table `[name]` (header to the next table header or the end)."""
    head = f"\n[{name}]\n"
    if head not in text:
        return text
    a = text.index(head)
    b = text.find("\n[", a + len(head) - 1)
    return text[:a + 1].rstrip("\n") + "\n" + (text[b:] if b >= 0 else "")
