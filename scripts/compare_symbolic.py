"""Compare the Pinocchio model with the symbolic model (and, for the forging robot, the paper).

At N seeded random assembled states and along a trajectory (for the forging robot the paper's:
q1 = q4 = πt/15, q12 = 0.1 + 0.01t, q22 = 0.15 + 0.005t, t in [0, 15] s), the script compares

* Pinocchio (hybrid_pin.HybridRobot, and hybrid_pin.reduction.ReducedDynamics when present)
  against the symbolic model generated from the same spec (hybrid_pin.symbolic): closure
  residuals (also off the closure), end effector, J_u, J_z, J_z⁻¹J_u, R, Ṙu̇, M, Cṡ, g, M̄,
  C̄u̇, Ḡ and τ_u for random u̇, ü (tolerance ``TOL_SYMBOLIC``);
* for the forging robot, every printed entry of robots/forging/paper_equations.py (residuals,
  end effector, centres of mass, angular velocities, potential energy, J_u, J_z and the R they
  give) against both; an entry that disagrees with both is listed with its magnitude and
  fails the script unless ``paper_equations.EXCLUDED`` lists it.

Usage::

    python scripts/compare_symbolic.py [--robot forging|A|B|C|D|A_cylinder|mixed|SPEC.yaml]
                                       [--samples N] [--json OUT]

Exit status 0 when every comparison passes, 1 otherwise, 2 when the straight-line trajectory
crosses a dead centre (or leaves a loop's assembly mode): the script names the loop and the
sample, without a traceback (pick another --seed, or widen nothing: the branch ends there),
and 2 with the reason when the symbolic model does not cover the robot (a ``6d`` closure).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path
from types import ModuleType

import numpy as np
import pinocchio as pin

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.kernels.at_state import state_velocity_maps
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.symbolic import SymbolicModel, build_symbolic_model


def _load_helper(name: str) -> ModuleType:
    """A helper module beside this script, imported by path (scripts/ is no package)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up by name
    spec.loader.exec_module(mod)
    return mod


_paper = _load_helper("paper_check")
Stat, PaperCheck, load_paper = _paper.Stat, _paper.PaperCheck, _paper.load_paper
JZ_KEY, PERTURBATION = _paper.JZ_KEY, _paper.PERTURBATION

ROOT = Path(__file__).resolve().parent.parent

#: symbolic vs Pinocchio: |a - b| / max(1, |b|_inf) (relative, absolute near zero); both are
#: exact models of the same spec, so only float rounding through cse'd expressions remains
TOL_SYMBOLIC = 1e-9
SEED = 20200410
FORGING_U_RANGES = [(-np.pi, np.pi), (0.05, 0.3), (0.05, 0.3), (-np.pi, np.pi)]



def log(msg: str) -> None:
    """Progress on stderr."""
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------- robots and states
def load_case(name: str) -> tuple[hp.ArmSpec, hp.HybridRobot]:
    """(spec, robot) of a --robot value (an example name or a description file)."""
    spec = examples.example_spec(name)
    return spec, hp.build_robot(spec)


def u_ranges(spec: hp.ArmSpec, robot: hp.HybridRobot) -> list[tuple[float, float]]:
    """Sampling range of each actuated joint: the forging ranges, else the joint limits."""
    if spec.name == "forging":
        return FORGING_U_RANGES
    out = []
    for name in robot.u_names:
        lim = next(lk.joint.limits for lk in spec.links if lk.joint.name == name)
        lo, hi = lim.lower, lim.upper
        if robot.joint_types[name] == "revolute":
            lo, hi = max(lo, -np.pi), min(hi, np.pi)
        pad = 0.05 * (hi - lo)
        out.append((lo + pad, hi - pad))
    return out


def random_states(robot, ranges, n, rng):
    """n assembled (s, u, du, ddu) at random u (draws that do not assemble are redrawn)."""
    out, tries = [], 0
    scale = np.array([1.0 if robot.joint_types[nm] == "revolute" else 0.1
                      for nm in robot.u_names])
    while len(out) < n:
        tries += 1
        if tries > 50 * n:
            raise RuntimeError(f"only {len(out)} of {n} random states assembled")
        u = np.array([rng.uniform(lo, hi) for lo, hi in ranges])
        try:
            s = robot.assemble(u)
        except hp.HybridPinError:
            continue
        out.append((s, u, scale * rng.normal(size=len(u)), scale * rng.normal(size=len(u))))
    return out


def trajectory_states(spec, robot, ranges, n, rng):
    """States along the paper's trajectory (forging) or a straight line in u (others)."""
    t = np.linspace(0.0, 15.0, n)
    if spec.name == "forging":
        rate = np.array([np.pi / 15, 0.01, 0.005, np.pi / 15])
        U = np.array([0.0, 0.1, 0.15, 0.0]) + np.outer(t, rate)
    else:
        a = np.array([rng.uniform(lo, hi) for lo, hi in ranges])
        b = np.array([rng.uniform(lo, hi) for lo, hi in ranges])
        rate = (b - a) / 15.0
        U = a + np.outer(t, rate)
    try:
        S = robot.assemble_trajectory(U)
    except (hp.AssemblyModeError, hp.SingularConfigurationError, hp.LoopClosureError) as exc:
        raise TrajectoryCrossesDeadCentre(getattr(exc, "loop", "?"),
                                          getattr(exc, "sample", None), str(exc)) from exc
    return [(S[k], U[k], rate.copy(), np.zeros_like(rate)) for k in range(n)]


class TrajectoryCrossesDeadCentre(hp.HybridPinError):
    """The compared trajectory leaves the loops' declared branch (exit 2)."""

    def __init__(self, loop: str, sample: int | None, detail: str) -> None:
        self.loop, self.sample = loop, sample
        near = "" if sample is None else f" near sample {sample}"
        super().__init__(f"the trajectory crosses a dead centre of loop {loop!r}{near} (or "
                         f"leaves its assembly mode); try another --seed. Solver: "
                         f"{detail.splitlines()[0]}")


# ---------------------------------------------------------------------- the two models
def pinocchio_terms(robot, reduced, s, u, du, ddu) -> dict[str, np.ndarray]:
    """Every compared quantity from Pinocchio at an assembled state."""
    model, data = robot.model, robot.data
    ju, jz = robot.split_jacobian(s)
    ds = robot.velocity(s, du)
    out = {"residual": robot.residual(s), "end effector": robot.frame_position(s),
           "J_u": ju, "J_z": jz, "J_z^-1 J_u": np.linalg.solve(jz, ju) if jz.size else ju}
    g = pin.computeGeneralizedGravity(model, data, s).copy()
    c_ds = pin.nonLinearEffects(model, data, s, ds).copy() - g
    if reduced is not None:
        terms = reduced.compute_terms(s, ds)
        R, rdu, M = terms.R, terms.Rdot_du, terms.M
        m_bar, c_bar, g_bar = terms.M_bar, terms.C_bar_du, terms.G_bar
        res = reduced.inverse_dynamics(u, du, ddu, guess=s)
        diff = res.s - s
        rev = [robot.joint_types[n] == "revolute" for n in robot.model.names[1:]]
        diff[rev] = (diff[rev] + np.pi) % (2.0 * np.pi) - np.pi  # same angles up to 2π
        if np.abs(diff).max() > 1e-8:
            raise RuntimeError(f"ReducedDynamics assembled another branch at u = {u}")
        tau = res.tau_u
    else:
        R = state_velocity_maps(robot, s)[0]
        rdu = robot.acceleration(s, ds, np.zeros(robot.n_u))
        rdu[robot.u_idx] = 0.0
        M = pin.crba(model, data, s).copy()
        M = np.triu(M) + np.triu(M, 1).T
        m_bar, c_bar, g_bar = R.T @ M @ R, R.T @ (M @ rdu + c_ds), R.T @ g
        dds = robot.acceleration(s, ds, ddu)
        tau = R.T @ (M @ dds + c_ds + g)
    out.update({"R": R, "Rdot u_dot": rdu, "M": M, "C s_dot": c_ds, "g": g, "M_bar": m_bar,
                "C_bar u_dot": c_bar, "G_bar": g_bar, "tau_u": tau})
    return out


def symbolic_terms(sm: SymbolicModel, s, ds, ddu) -> dict[str, np.ndarray]:
    """The same quantities from the generated symbolic model."""
    ju, jz = sm.compute_split_jacobian(s)
    mf = sm.compute_minimal_form(s, ds)
    return {"residual": sm.compute_residual(s), "end effector": sm.compute_end_effector(s),
            "J_u": ju, "J_z": jz, "J_z^-1 J_u": np.linalg.solve(jz, ju) if jz.size else ju,
            "R": mf.R, "Rdot u_dot": mf.Rdot_du, "M": mf.M, "C s_dot": mf.C_ds, "g": mf.g,
            "M_bar": mf.M_bar, "C_bar u_dot": mf.C_bar_du, "G_bar": mf.G_bar,
            "tau_u": sm.compute_inverse_dynamics(s, ds, ddu)}


# ---------------------------------------------------------------------- main
def _table(rows: list[dict]) -> str:
    head = f"{'quantity':<34} {'max abs diff':>13} {'max rel diff':>13} {'tolerance':>10}  pass"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['quantity']:<34} {r['max_abs']:13.3e} {r['max_rel']:13.3e} "
                     f"{r['tolerance']:10.1e}  {'ok' if r['pass'] else 'FAIL'}")
    return "\n".join(lines)


def compare(robot_name: str, samples: int, seed: int = SEED,
            spec_override: hp.ArmSpec | None = None,
            symbolic: SymbolicModel | None = None) -> dict:
    """Run every comparison; ``spec_override`` builds the symbolic model from another spec;
    ``symbolic`` is a model already built from the robot's spec in its orders (the tests'
    shared build), used instead of building one."""
    t0 = time.perf_counter()
    spec, robot = load_case(robot_name)
    log(f"[compare] {robot!r} loaded in {time.perf_counter() - t0:.1f} s; building the "
        "symbolic model ...")
    sm = symbolic or build_symbolic_model(spec_override or spec, list(robot.model.names[1:]),
                                          list(robot.z_names))
    log(f"[compare] symbolic model built in {sm.build_seconds:.1f} s")
    for lp in robot.loops:
        if lp.name in sm.rows and (sm.rows[lp.name].shape != lp.rows.shape
                                   or np.abs(sm.rows[lp.name] - lp.rows).max() > 1e-12):
            raise RuntimeError(f"loop {lp.name!r}: residual rows differ between the models")
    reduced = ReducedDynamics(robot) if ReducedDynamics is not None else None
    rng = np.random.default_rng(seed)
    ranges = u_ranges(spec, robot)
    states = random_states(robot, ranges, samples, rng)
    states += trajectory_states(spec, robot, ranges, max(samples, 2), rng)
    paper = PaperCheck(load_paper(), robot, sm) if spec.name == "forging" else None
    stats: dict[str, Stat] = {}
    for k, (s, u, du, ddu) in enumerate(states):
        ds = robot.velocity(s, du)
        a = pinocchio_terms(robot, reduced, s, u, du, ddu)
        b = symbolic_terms(sm, s, ds, ddu)
        for name in a:
            stats.setdefault(name, Stat(TOL_SYMBOLIC)).add(b[name], a[name])
        s_off = s + PERTURBATION * rng.normal(size=s.size)
        stats.setdefault("residual (off the closure)", Stat(TOL_SYMBOLIC)).add(
            sm.compute_residual(s_off), robot.residual(s_off))
        if paper is not None:
            paper.add_state(s, ds, rng)
        if (k + 1) % 10 == 0 or k + 1 == len(states):
            log(f"[compare] {k + 1}/{len(states)} states")
    rows = [st.row(name) for name, st in stats.items()]
    ok = all(r["pass"] for r in rows)
    out = {"robot": spec.name, "samples": samples, "states": len(states), "seed": seed,
           "pinocchio_path": "ReducedDynamics" if reduced is not None else "direct",
           "build_seconds": sm.build_seconds, "symbolic": rows}
    if paper is not None:
        prow, pok = paper.report()
        out["paper"] = {"entries_compared": paper.n_entries(), "disagreements": prow,
                        "pass": pok}
        ok &= pok
    out["pass"] = bool(ok)
    out["seconds"] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point: print the tables, write the JSON, return 0 if everything passes."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robot", default="forging",
                    help="forging, A, B, C, D, A_cylinder, mixed or a .yaml description")
    ap.add_argument("--samples", type=int, default=20, help="random states (default 20)")
    ap.add_argument("--json", type=Path, default=None, help="write the results as JSON")
    ap.add_argument("--seed", type=int, default=SEED)
    args = ap.parse_args(argv)
    try:
        res = compare(args.robot, args.samples, args.seed)
    except TrajectoryCrossesDeadCentre as exc:
        print(f"compare_symbolic: {exc}", file=sys.stderr)
        return 2
    except hp.HybridPinError as exc:  # a robot the symbolic model does not cover (6d closures)
        print(f"compare_symbolic: cannot compare {args.robot}: {exc}", file=sys.stderr)
        return 2
    print(f"Pinocchio vs symbolic model: {res['robot']} ({res['states']} states, "
          f"Pinocchio path: {res['pinocchio_path']}, build {res['build_seconds']:.1f} s)")
    print(_table(res["symbolic"]))
    if "paper" in res:
        pap = res["paper"]
        print(f"\nPaper (robots/forging/paper_equations.py): {pap['entries_compared']} printed "
              f"entries compared; {len(pap['disagreements'])} disagree with both models:")
        for r in pap["disagreements"]:
            tag = f"EXCLUDED: {r['excluded_as']!r}" if r["excluded_as"] else "NOT EXCLUDED"
            print(f"  {r['entry']:<42} |diff| up to {r['vs_pinocchio_max_abs']:.3g} "
                  f"(Pinocchio), {r['vs_symbolic_max_abs']:.3g} (symbolic)  [{tag}]")
    print(f"\n{'PASS' if res['pass'] else 'FAIL'} in {res['seconds']:.1f} s")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=2), encoding="utf-8")
    return 0 if res["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
