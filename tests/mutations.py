"""Mutation check: plant plausible bugs one at a time and see whether the default suite catches them.

Each mutation replaces one exact piece of `src/egjax` (the text must occur exactly once) in a
copy of the project, then runs the test files that should catch it (default markers, stopping at
the first failure) with the copy first on `sys.path`. A mutation is *caught* when pytest fails.

    python tests/mutations.py [--only NAME,NAME] [--list] [--jobs 1]

Prints a table (mutation, files, caught, seconds) and exits 1 if any mutation survives.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = pathlib.Path(__file__).resolve().parent.parent

# name: (file, old, new, test files)
MUTATIONS = {
    # --- the table of the issue that asked for this script
    "G12 rho^2/w sign": ("_stroh.py", "rho2_w_K=rho**2 / w + 1.0 / K22", "rho2_w_K=-(rho**2) / w + 1.0 / K22", ["test_reference.py"]),
    "paper moduli at D, not D_R": ("_scene.py", "        return D * lam**2\n", "        return D\n", ["test_reference.py"]),
    "tau_rr = 0 inside G": ("_impedance.py", "stroh_from_components(_components(scene, loc), tau_rr)",
                            "stroh_from_components(_components(scene, loc), 0.0 * tau_rr)",
                            ["test_reference.py"]),
    "kappa with m + 1": ("_methods/outer_riccati.py", "        kappa = jnp.sqrt(m * (m + 1.0))\n        Zi = inner_impedance(scene, kappa)\n"
                         "        sol, bound = self._riccati(",
                         "        kappa = jnp.sqrt((m + 1.0) * (m + 2.0))\n        Zi = inner_impedance(scene, kappa)\n"
                         "        sol, bound = self._riccati(",
                         ["test_reference.py"]),
    "sweep m labels in config order": ("_sweep/store.py", 'coords["m"] = np.asarray(modes)', 'coords["m"] = np.asarray(cfg.grid["m"])',
                                       ["test_sweep.py"]),
    "config hash ignores [solver]": ("_sweep/config.py", "output=dict(path=self.path), solver=self.solver)",
                                     "output=dict(path=self.path))", ["test_sweep.py"]),
    "pole rejection removed": ("_search.py", "return xp.isfinite(f_best) & (xp.abs(f_best) <= pole_factor * scale)",
                               "return xp.isfinite(f_best)", ["test_search.py"]),
    "invalid point does not end the scan": ("_search.py", "return open_ & change, open_ & ~valid",
                                            "return open_ & change, open_ & ~valid & first", ["test_search.py"]),
    "mode propagator G11 - G12 Z": ("_modes.py", "dPsi = (G11 + G12 @ Z) @ Psi", "dPsi = (G11 - G12 @ Z) @ Psi",
                                    ["test_reference.py"]),
    # --- further plausible slips
    "Eq. 58 sign of -2P": ("_impedance.py", "jnp.stack([-2.0 * P, P * k], -1)", "jnp.stack([2.0 * P, P * k], -1)",
                           ["test_reference.py"]),
    "consistent voltage from Eq. 29": ("_scene.py", "        from ._constitutive import consistent_field_constant\n\n"
                                       "        return consistent_field_constant(scene, lam_i, gamma, eta, rule)",
                                       "        return Paper().field_constant(scene, lam_i, gamma, eta, rule)", ["test_reference.py"]),
    "Gent J_m halved in the log": ("_energies/gent.py", "return -0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / self.Jm)",
                                   "return -0.5 * self.Jm * jnp.log1p(-(I1 - 3.0) / (2 * self.Jm))",
                                   ["test_reference.py"]),
    "J_g = gamma eta": ("_kinematics.py", "    return gamma * eta**2\n", "    return gamma * eta\n", ["test_reference.py"]),
    "growth path gamma = (eta-1) Gv + 1": ("_kinematics.py", "return (eta - 1.0) / scene.Gv + 1.0",
                                           "return (eta - 1.0) * scene.Gv + 1.0", ["test_reference.py"]),
    "extreme: max also for Gv > 1": ("_critical.py", "sign = xp.where(xp.asarray(Gv) < 1.0, 1.0, -1.0)",
                                     "sign = xp.where(xp.asarray(Gv) < 1.0, 1.0, 1.0)", ["test_critical.py"]),
    "Chandrupatla IQI sign": ("_bracket.py", "t_iqi = fa / (fb - fa) * fc / (fb - fc) + (c - a)",
                              "t_iqi = fa / (fb - fa) * fc / (fb - fc) - (c - a)", ["test_search.py"]),
    "push-forward a0 a1 for A1212": ("_constitutive.py", "A1212=H[3, 3] * a0 * a0", "A1212=H[3, 3] * a0 * a1", ["test_moduli.py"]),
    "K4 and K5 swapped": ("_energies/dielectrics.py", "0.5 * (self.alpha * K4 + self.beta * K5)",
                          "0.5 * (self.alpha * K5 + self.beta * K4)", ["test_moduli.py"]),
    "no blow-up detection": ("_methods/_abstract.py", "return method.blowup * (1.0 + jnp.abs(scene.P)) * (1.0 + kappa**2) * jnp",
                             "return 1e300 * (1.0 + jnp.abs(scene.P)) * (1.0 + kappa**2) * jnp", ["test_critical.py"]),
    "Riccati quadratic term sign": ("_impedance.py", "dZ = G21 + G22 @ Z - Z @ G11 - Z @ G12 @ Z",
                                    "dZ = G21 + G22 @ Z - Z @ G11 + Z @ G12 @ Z", ["test_reference.py"]),
    "program key ignores the structure": ("_programs.py", 'ident = "|".join([name, str(treedef),', 'ident = "|".join([name,',
                                          ["test_cli_modes.py"]),
    "implicit derivative sign": ("_sensitivity.py", "deta = jnp.where(code == status_code(RESULTS.ok), -dg / g_eta, jnp.nan)",
                                 "deta = jnp.where(code == status_code(RESULTS.ok), dg / g_eta, jnp.nan)",
                                 ["test_sensitivity.py"]),
    "ratio derivative sign (egjax.sensitivity)": ("_sensitivity.py", "lambda gs, rs: -r_eta * gs / g_eta + rs",
                                                  "lambda gs, rs: r_eta * gs / g_eta + rs", ["test_sensitivity.py"]),  # two routes
    "branch-jump test off": ("_continuation.py",
                             "ok = ok & (first | (correction <= accept * scale + 1e-10 * jnp.abs(tr.lam))) & (hi > lo)",
                             "ok = ok & (hi > lo)", ["test_base_state.py"]),
    "continuation steps over the load ramp's end": ("_continuation.py", "jnp.where(tr.s < 1.0, 1.0 - tr.s, jnp.inf))",
                                                    "jnp.inf)", ["test_properties.py"]),
    "path tangent from below at the ramp's end": ("_continuation.py", "eta = jnp.where(s >= 1.0, s, 1.0)",
                                                  "eta = jnp.where(s > 1.0, s, 1.0)", ["test_continuation.py"]),
    "corrector's tangent F_s sign": ("_continuation.py", "return f, f_l, (f_s, c, c_l)", "return f, f_l, (-f_s, c, c_l)",
                                     ["test_base_state.py"]),
    "Newton iterates not kept in the admissible interval": ("_base_state.py", "new = jnp.clip(x - f / df, lo, hi)",
                                                             "new = x - f / df", ["test_continuation.py"]),
    # (was "sweep accepts an unhashable method": dropping the isinstance test became an equivalent
    # mutant when the membership test moved from a set to a tuple, which never hashes its operand)
    "sweep accepts an unknown method name": ("_sweep/config.py", "if not isinstance(v, str) or v not in (AUTO, *METHOD_NAMES):",
                                             "if not isinstance(v, str):", ["test_properties.py"]),
    "electric stress term dropped": ("_constitutive.py", "        return hoop + jax.jvp(lambda z0, z1: _electric_on_family(",
                                     "        return hoop + 0.0 * jax.jvp(lambda z0, z1: _electric_on_family(",
                                     ["test_tabulated.py"]),  # (the branch of principal-stretch energies: Ogden)
    # --- round 3 (issue 28): the energies beyond Gent, the safety rules of the search and the
    # continuation, the data paths of sweeps and the CLI; one or more per behaviour the suite missed
    "Gent-Gent I2 term weight c2/2": ("_energies/gent.py", "+ 1.5 * self.c2 * jnp.log(I2 / 3.0)",
                                      "+ 0.5 * self.c2 * jnp.log(I2 / 3.0)", ["test_energy_closed_forms.py"]),
    "saturating field factor slip": ("_energies/dielectrics.py", "K5 * (1.0 + K5 / (2.0 * self.d_sat**2))",
                                     "K5 * (1.0 + K5 / self.d_sat**2)", ["test_energy_closed_forms.py"]),
    "K6 term without its 1/2": ("_energies/dielectrics.py", "0.5 * (self.alpha * K4 + self.beta * K5 + self.gamma6 * K6)",
                                "0.5 * (self.alpha * K4 + self.beta * K5) + self.gamma6 * K6",
                                ["test_energy_closed_forms.py"]),
    "continuation out of steps reported ok": ("_continuation.py", "RESULTS.where(short, RESULTS.no_equilibrium,",
                                              "RESULTS.where(short, RESULTS.ok,",
                                              ["test_safety_rules.py"]),
    "search out of iterations reported ok": ("_search.py", "np.where(out_of_steps, CODES.budget_exhausted, result)",
                                             "np.where(out_of_steps, result, result)", ["test_safety_rules.py"]),
    "refinement uses a failed solve's value": ("_search.py", "        usable = base_ok & ok & np.isfinite(value)\n",
                                               "        usable = base_ok & np.isfinite(value)\n", ["test_safety_rules.py"]),
    "failed refinement does not say where": ("_search.py", "        eta_end[p[bad], j[bad]] = xt[bad]\n",
                                             "        eta_end[p[bad], j[bad]] = eta_end[p[bad], j[bad]]\n",
                                             ["test_safety_rules.py"]),
    "only riccati_blowup voids the extreme": ("_critical.py",
                                              "failed = xp.isin(crit.result, xp.asarray(METHOD_FAILURE_CODES)) & act",
                                              "failed = (crit.result == CODES.riccati_blowup) & act",
                                              ["test_safety_rules.py"]),
    "branch stability flag flipped": ("_limits.py", "stab = jnp.where(good, stab.at[k_new].set(F_l > 0), stab)",
                                      "stab = jnp.where(good, stab.at[k_new].set(F_l < 0), stab)", ["test_safety_rules.py"]),
    "first event: the last mode to wrinkle": ("_events.py", "j = int(np.nanargmin(np.where(ok, eta, np.nan)))",
                                              "j = int(np.nanargmax(np.where(ok, eta, np.nan)))", ["test_safety_rules.py"]),
    "a padding lane searched and counted": ("_api.py", "jnp.asarray(np.arange(b) < m.size)", "jnp.asarray(np.arange(b) <= m.size)",
                                            ["test_padding.py"]),
    "m_cr stored as int8 (netCDF and zarr)": ("_sweep/points.py", "m_cr=np.int32", "m_cr=np.int8", ["test_padding.py"]),
    "pool task gets one retry fewer": ("_distributed.py", "if attempts[k] > retries:", "if attempts[k] >= retries:",
                                       ["test_exit_codes.py"]),
    "in-process task gets one retry fewer": ("_distributed.py",
                                             "for attempt in range(retries + 1):\n                try:\n"
                                             "                    res = run_task(cfg_json, k, zarr_path)\n"
                                             "                    break\n                except Exception as e:  # "
                                             "reported with the task's points\n                    if attempt == retries:",
                                             "for attempt in range(retries):\n                try:\n"
                                             "                    res = run_task(cfg_json, k, zarr_path)\n"
                                             "                    break\n                except Exception as e:  # "
                                             "reported with the task's points\n                    if attempt == retries - 1:",
                                             ["test_exit_codes.py"]),
    "sensitivity --map exits 0 with a failed point": ("cli.py", 'return 0 if all(p["status"] == records.STATUS.ok for p in rec["map"]) else 1',
                                                      "return 0", ["test_exit_codes.py"]),
    "cgr exit 1 only for riccati_blowup": ("cli.py", 'for r in rec["results"]} & set(METHOD_FAILURES))',
                                           'for r in rec["results"]} & {"riccati_blowup"})',
                                           ["test_exit_codes.py"]),
    "sensitivity exits 0 at a non-ok status": ("cli.py", 'seconds=time.perf_counter() - t0)\n    _emit(args, rec)\n    return 0 if rec["status"] == records.STATUS.ok else 1\n\n\n#',
                                               'seconds=time.perf_counter() - t0)\n    _emit(args, rec)\n    return 0\n\n\n#',
                                               ["test_exit_codes.py"]),
    "base exits 0 at a non-ok status": ("cli.py", 'gamma=gamma, eta=eta, lambda_i=lam_i, seconds=time.perf_counter() - t0)\n    _emit(args, rec)\n    return 0 if rec["status"] == records.STATUS.ok else 1\n',
                                        'gamma=gamma, eta=eta, lambda_i=lam_i, seconds=time.perf_counter() - t0)\n    _emit(args, rec)\n    return 0\n', ["test_exit_codes.py"]),
    "voltage for a stretch always from the quadratic": ("_base_state.py", "    if type(scene.electric).linear:\n        return V\n",
                                                         "    if True:\n        return V\n",
                                                         ["test_energy_closed_forms.py"]),
    "sweep exits 0 with failed tasks": ("cli.py", "        sys.stderr.write(f\"egjax: {' '.join(str(e).split())}\\n\")\n        return 1\n",
                                        "        sys.stderr.write(f\"egjax: {' '.join(str(e).split())}\\n\")\n        return 0\n",
                                        ["test_exit_codes.py"]),
    # --- round 4 (issue 24): the tabulated method, its table and the API's fallback
    "tabulated: det sign of the flip not restored": ("_methods/tabulated_riccati.py",
                                                     "det = -det if n == 3 else det", "det = det",
                                                     ["test_tabulated.py"]),
    "tabulated: Z_i of Eq. 58 with +2P": ("_methods/tabulated_riccati.py", "zi = [[-2.0 * P, P * kappa]",
                                          "zi = [[2.0 * P, P * kappa]", ["test_tabulated.py"]),
    "tabulated: coarse tables accepted": ("_methods/tabulated_riccati.py", "resolved = tables.tail <= method.table_tol",
                                          "resolved = tables.tail <= jnp.inf", ["test_tabulated.py"]),
    "tabulated: off-diagonal entries left out of the error norm": (
        "_methods/tabulated_riccati.py", "return tuple(1.0 if i == j else 2.0 for i, j in _pairs(n))",
        "return tuple(1.0 if i == j else 0.0 for i, j in _pairs(n))", ["test_tabulated.py"]),
    "API: no fallback for coarse tables": ("_methods/_choice.py", 'np.any(out["result"] == CODES.coarse_table, axis=1)',
                                           'np.any(out["result"] == -1, axis=1)', ["test_tabulated.py"]),
    # --- round 5 (issue 34): the table's resolution estimate and fallback, the method a store names,
    # where a path that ended says it stopped
    "tabulated: tail estimate too small (coarse accepted)": (
        "_stroh_table.py", "tail = jnp.max(last[-1] + last[-2]) / jnp.maximum(1.0, stiff)",
        "tail = 1e-3 * jnp.max(last[-1] + last[-2]) / jnp.maximum(1.0, stiff)", ["test_tabulated.py"]),
    "tabulated: tail estimate too large (fine refused)": (
        "_stroh_table.py", "tail = jnp.max(last[-1] + last[-2]) / jnp.maximum(1.0, stiff)",
        "tail = 1e3 * jnp.max(last[-1] + last[-2]) / jnp.maximum(1.0, stiff)", ["test_tabulated.py"]),
    "fallback drops the user's table tolerance": (
        "_methods/_choice.py", "out.append(TabulatedRiccati(method.integrator, nodes=n, table_tol=method.table_tol, "
        "blowup=method.blowup))", "out.append(TabulatedRiccati(method.integrator, nodes=n, blowup=method.blowup))",
        ["test_tabulated.py"]),
    "fallback only where every mode is coarse": (
        "_methods/_choice.py", 'np.any(out["result"] == CODES.coarse_table, axis=1)',
        'np.all(out["result"] == CODES.coarse_table, axis=1)', ["test_tabulated.py"]),
    "a worker solves with its own task's table": (
        "_distributed.py", "solve_points(pts, sorted(cfg.grid[\"m\"]), solver, progress=False, method=method)",
        "solve_points(pts, sorted(cfg.grid[\"m\"]), solver, progress=False)", ["test_distributed.py"]),
    "a store names the default table": ("_sweep/points.py", "    if save is not None:\n        return method\n",
                                        "    if save is not None:\n        return settings.impedance_method([])\n",
                                        ["test_sweep.py"]),
    "an ended path reports the grid point before": (
        "_search.py", "eta_stop = np.where(tr.s >= 1.0, tr.s, 1.0)[:, None]", "eta_stop = eta_prev", ["test_continuation.py"]),
    # --- round 6: files written whole
    "Ctrl-C leaves the temporary file of a write": ("cli.py", "        files.remove_in_flight()\n", "        pass\n",
                                                    ["test_sweep_faults.py"]),
    "a failed write leaves its temporary file": ("_files.py", "    except BaseException:\n        _remove(tmp)\n",
                                                 "    except BaseException:\n        pass\n", ["test_sweep_faults.py"]),
    "no Ctrl-C handler while the command starts": ("__init__.py", '== "egjax":  # the console script', '== "-":  #',
                                                   ["test_exit_codes.py"]),
    "paper convention accepted with another coupling (both fronts)": (
        "_energies/_registry.py", 'if not diel.cls.paper and "paper" in conventions:', "if False:",
        ["test_registry.py"]),
    "events: the modes' end never marked": ("_records.py", 'EVENTS[int(ev["event"][i, j])] == "wrinkling" and at_edge(',
                                            'False and at_edge(', ["test_figures.py"]),
    "sweep store: m_cr_at_edge all 0": ("_sweep/points.py", "return np.array([int(at_edge(int(x), modes)) if x >= 0",
                                        "return np.array([0 if x >= 0", ["test_sweep.py"]),
    "scene_params drops the dielectric's parameters": (
        "_scene.py", "out.update(dielectric=diel.name, electric=True, **diel.values(scene.electric))",
        "out.update(dielectric=diel.name, electric=True)", ["test_registry.py"]),
    "CSV rounds its numbers": ("_csv.py", "return repr(v)  # every digit", "return f'{v:.6g}'  #", ["test_cli_modes.py"]),
    "panel table: a title of the gallery changed": ("_figures.py", '"(c) extreme CGR against beta"',
                                                    '"(c) extreme CGR vs beta"', ["test_gallery.py"]),
    "limits figure: folds at the wrong coordinate": ("plot.py", 'ax.plot([f["lambda_i"] for f in folds], [f[value] for f',
                                                     'ax.plot([f["lambda_o"] for f in folds], [f[value] for f',
                                                     ["test_figures.py"]),
    "a resumed sweep counts nothing reused": ("_sweep/driver.py", "reused = sum(bool(have(k)) for k in range(len(jobs)))",
                                              "reused = 0", ["test_sweep.py"]),
}


def run_one(name, spec, keep_going=False):
    fname, old, new, tests = spec
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="egjax-mut-"))
    try:
        shutil.copytree(ROOT / "src", tmp / "src")
        shutil.copytree(ROOT / "tests", tmp / "tests", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", tmp / "pyproject.toml")
        shutil.copy(ROOT / "README.md", tmp / "README.md")
        shutil.copytree(ROOT / "notebooks", tmp / "notebooks")
        path = tmp / "src" / "egjax" / fname
        text = path.read_text()
        if text.count(old) != 1:
            return name, tests, f"pattern found {text.count(old)} times", 0.0
        path.write_text(text.replace(old, new))
        env = dict(os.environ, PYTHONPATH=str(tmp / "src"), EGJAX_CACHE=str(tmp / "cache"))
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider"] + ([] if keep_going else ["-x"])
        p = subprocess.run(cmd + [str(tmp / "tests" / t) for t in tests], cwd=tmp, env=env, capture_output=True,
                           text=True)
        dt = time.perf_counter() - t0
        if p.returncode == 0:
            return name, tests, "SURVIVED", dt
        if p.returncode in (1, 2) and ("failed" in p.stdout or "error" in p.stdout.lower()):
            return name, tests, "caught", dt
        return name, tests, f"pytest exit {p.returncode}", dt
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--jobs", type=int, default=1, help="mutations run side by side (each in its own copy)")
    args = ap.parse_args()
    wanted = set(args.only.split(",")) | {args.only}  # a name may itself hold a comma
    names = [n for n in MUTATIONS if not args.only or n in wanted]
    if args.list:
        print("\n".join(names))
        return 0
    rows = []
    print(f"{'mutation':<40} {'tests':<40} {'result':<10} seconds", flush=True)
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:  # each mutation is its own subprocess
        for r in pool.map(lambda n: run_one(n, MUTATIONS[n]), names):
            rows.append(r)
            print(f"{r[0]:<40} {','.join(r[1]):<40} {r[2]:<10} {r[3]:.0f}", flush=True)
    survived = [r for r in rows if r[2] != "caught"]
    print(f"{len(rows) - len(survived)} of {len(rows)} caught")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
