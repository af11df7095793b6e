"""Mutation smoke test: do the tests notice a one-line bug in the numeric core?

Each mutation replaces one line fragment of ``hybrid_pin`` (a sign, an operand order, a
disabled check) in a temporary **copy** of the repository (the working tree is never
touched), then runs the test files relevant to it there. A mutation whose tests fail is
*killed*; one whose tests pass *survived* (a bug of that kind would go unnoticed). Before the
mutants, every test selection is run once unmutated in its own copy: a selection that fails
there makes its mutants meaningless (reported as ``baseline failed``). A fragment that no
longer occurs in the source (the code moved on) is reported as ``not applicable``.

Usage::

    python scripts/mutation_smoke.py [--only NAME ...] [--json out/mutation_smoke.json]
                                     [--timeout 900]

Prints a table (mutation, file, tests, outcome, seconds) and writes it as JSON; exits 1 if a
mutation of the list survived or a baseline failed. ``pytest -m slow tests/test_mutation_smoke.py``
runs it as a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: not copied: environments, caches, outputs and git metadata
IGNORE = shutil.ignore_patterns(".venv", ".git", "out", "__pycache__", ".pytest_cache",
                                ".hypothesis", ".mypy_cache", ".ruff_cache", "*.egg-info")


@dataclass(frozen=True)
class Mutation:
    """One line fragment of the numeric core replaced by another, and the tests that judge it."""

    name: str
    path: str          # relative to the repository root
    old: str           # must occur exactly once in the file
    new: str
    tests: tuple[str, ...]
    why: str


MUTATIONS = (
    Mutation("row-orientation", "hybrid_pin/topology.py",
             "return e1, np.cross(axis, e1)", "return e1, np.cross(e1, axis)",
             ("tests/reduction/test_multipliers.py",),
             "second in-plane row e2 = e1 x n: pin forces reported in a left-handed frame"),
    Mutation("coupled-dead-centre-off", "hybrid_pin/closures.py",
             "    if sig[-1] < SINGULAR_TOL:", "    if False:",
             ("tests/test_closures.py",),
             "the coupled-J_z branch of the dead-centre check never raises"),
    Mutation("6d-angular-drift-sign", "hybrid_pin/kernels/compiled_math.py",
             "                g += blk[r, 3] * e0 + blk[r, 4] * e1 + blk[r, 5] * e2",
             "                g -= blk[r, 3] * e0 + blk[r, 4] * e1 + blk[r, 5] * e2",
             ("tests/kernels/test_compiled_math.py",),
             "the engine's angular rows of the 6d drift with the wrong sign (zero on planar "
             "loops)"),
    Mutation("block-dead-centre-off", "hybrid_pin/closures.py",
             "            if singular.size:  # the first in loop order: a dead centre upstream is "
             "the cause", "            if False:  # the first in loop order: a dead centre "
             "upstream is the cause",
             ("tests/test_closures.py",),
             "the block-triangular dead-centre check never raises"),
    Mutation("residual-sign", "hybrid_pin/kernels/compiled_math.py",
             "d0, d1, d2 = ps[0] - pp[0], ps[1] - pp[1], ps[2] - pp[2]",
             "d0, d1, d2 = pp[0] - ps[0], pp[1] - ps[1], pp[2] - ps[2]",
             ("tests/kernels/test_compiled_math.py",),
             "the engine's point-loop residual f with the opposite sign of its Jacobian"),
    Mutation("multiplier-sign", "hybrid_pin/reduction/multipliers.py",
             "return -np.linalg.solve(jz.T, tau[robot.z_idx])",
             "return np.linalg.solve(jz.T, tau[robot.z_idx])",
             ("tests/reduction/test_multipliers.py",),
             "λ with the wrong sign: pins push where they pull"),
    Mutation("rdot-sign", "hybrid_pin/kernels/compiled_calls.py",
             "        out[ix[i]] = -out[ix[i]]", "        out[ix[i]] = out[ix[i]]",
             ("tests/reduction/test_velocity.py::test_rdot_du_matches_central_difference",
              "tests/reduction/test_fast.py"),
             "the engine forms Ṙu̇ with the wrong sign (+J_z⁻¹ γ; one state and N)"),
    Mutation("assembly-mode-sign", "hybrid_pin/closures.py",
             "return 0 if abs(v) < MODE_FLAT_TOL else (1 if v > 0 else -1)",
             "return 0 if abs(v) < MODE_FLAT_TOL else (-1 if v > 0 else 1)",
             ("tests/assembly/test_robust.py", "tests/assembly/test_trajectory.py",
              "tests/test_kinematics.py"),
             "assembly modes mirrored: the other branch of every loop"),
    Mutation("block-solve-others-sign", "hybrid_pin/kernels/compiled_linalg.py",
             "                    v -= jac[row, q] * out[q, c]",
             "                    v += jac[row, q] * out[q, c]",
             ("tests/kernels/test_compiled_linalg.py", "tests/reduction/test_trajectory.py"),
             "the one block solve adds an earlier loop's term (R, H, Ṙu̇ of every robot whose "
             "loops read the z of earlier ones: the forging robot's theta3 and theta4)"),
    Mutation("block-solve-2x2", "hybrid_pin/kernels/compiled_linalg.py",
             "                out[c1, c] = (a[0, 0] * b1 - a[1, 0] * b0) / det",
             "                out[c1, c] = (a[0, 0] * b1 - a[0, 1] * b0) / det",
             ("tests/kernels/test_compiled_linalg.py", "tests/reduction/test_velocity.py"),
             "the one block solve's 2x2 blocks (every planar loop) solved transposed off the "
             "diagonal"),
    Mutation("block-solve-back-substitution", "hybrid_pin/kernels/compiled_linalg.py",
             "                v -= a[i, k] * a[k, r + c]",
             "                v += a[i, k] * a[k, r + c]",
             ("tests/kernels/test_compiled_linalg.py", "tests/reduction/test_fast.py"),
             "the one dense solve's back substitution with the wrong sign (the Newton step and "
             "the block solve's blocks larger than 2x2; the removed dense inverse and the "
             "walk's 2x2 solve each served part of the paths)"),
    Mutation("walk-flip-ignored", "hybrid_pin/assembly/trajectory.py",
             "    return robust_step(robot, U[k], S[k - 1].copy(), flipped, U[k - 1])",
             "    return robust_step(robot, U[k], S[k - 1].copy(), None, U[k - 1])",
             ("tests/reduction/test_trajectory.py",),
             "a walked motion through a dead centre jumps to the robust solver's branch"),
    Mutation("walk-loads-sign", "hybrid_pin/reduction/trajectory.py",
             "                full[k] -= ext.generalized_force(model, data, S[k])",
             "                full[k] += ext.generalized_force(model, data, S[k])",
             ("tests/reduction/test_loads.py",),
             "the walked inverse dynamics adds the loads' generalized force"),
    Mutation("full-check-off", "hybrid_pin/closures.py",
             "        if not worst <= STATE_TOL:",
             "        if False:",
             ("tests/test_closures.py",),
             "a spatial weld's position gap never checked: an orientation-only state accepted"),
    Mutation("engine-full-gap-position-off", "hybrid_pin/kernels/compiled_math.py",
             "            g = max(g, abs(lin[i]), abs(ang[i]))",
             "            g = max(g, abs(ang[i]))",
             ("tests/kernels/test_compiled_math.py",),
             "the compiled engine's full gap of a spatial weld ignores its position part"),
    Mutation("kernel-modes-of-one-loop", "hybrid_pin/kernels/stacked.py",
             "                for lp, axis in zip(self.loops, self.axes)]",
             "                for lp, axis in zip(self.loops[:1] * len(self.loops), self.axes)]",
             ("tests/kernels/test_init.py",),
             "the kernel's geometric branch check reads the first loop's label for every loop"),
    Mutation("newton-step-sign", "hybrid_pin/kernels/compiled_math.py",
             "            s[zidx[i]] -= dz[i]\n    return FAILED, math.nan\n",
             "            s[zidx[i]] += dz[i]\n    return FAILED, math.nan\n",
             ("tests/reduction/test_fast.py",),
             "the one Newton steps away from the root: every warm step fails and the robust "
             "solver serves (right numbers, slow; the removed Python Newton hid this)"),
    Mutation("cholesky-back-substitution", "hybrid_pin/kernels/compiled_terms.py",
             "            v -= low[k, i] * x[k]", "            v += low[k, i] * x[k]",
             ("tests/kernels/test_compiled.py::test_projections_equal_numpy",),
             "the one SPD solve's back substitution with the wrong sign (the removed numpy and "
             "Python solves of reduction/terms served without numba)"),
    Mutation("reduced-mass-halved", "hybrid_pin/kernels/compiled_terms.py",
             "            tmp[i, k] = acc\n", "            tmp[i, k] = 0.5 * acc\n",
             ("tests/kernels/test_compiled.py::test_projections_equal_numpy",
              "tests/reduction/test_derivatives.py::test_derivatives_match_central_differences"),
             "M̄ = Rᵀ M R halved in its one form (the derivatives formed their own M̄ before: "
             "now they call it too)"),
    Mutation("unmonitored-branch-accepted", "hybrid_pin/kernels/stacked.py",
             "            return self.modes() == self.wanted, np.nan",
             "            return True, np.nan",
             ("tests/reduction/test_fast.py", "tests/assembly/test_trajectory.py",
              "tests/assembly/test_robust.py"),
             "on arms the det signs do not decide (6d, Bennett, coupled) the compiled Newton's "
             "state is accepted in whatever branch it closed"),
    Mutation("compiled-coriolis-plus-gravity", "hybrid_pin/kernels/compiled_terms.py",
             "c0 += rmap[i, a] * (h[i] - g[i])",
             "c0 += rmap[i, a] * h[i]",
             ("tests/reduction/test_dynamics.py::"
              "test_acceleration_and_multipliers_match_constraint_dynamics",
              "tests/kernels/test_compiled.py"),
             "the compiled C̄ u̇ keeps the gravity (counted twice with Ḡ)"),
    Mutation("compiled-drift-coriolis", "hybrid_pin/kernels/compiled_math.py",
             "kw[j, 24] + al1 * x2 - al2 * x1 + om1 * vp2 - om2 * vp1",
             "kw[j, 24] + al1 * x2 - al2 * x1 - om1 * vp2 + om2 * vp1",
             ("tests/kernels/test_compiled.py",),
             "the compiled drift's centripetal term of one component with the wrong sign"),
    Mutation("compiled-prismatic-column", "hybrid_pin/kernels/compiled_math.py",
             "                    c0, c1, c2 = a0, a1, a2",
             "                    c0, c1, c2 = -a0, -a1, -a2",
             ("tests/kernels/test_compiled.py",),
             "the compiled Jacobian column of a prismatic joint (a cylinder) reversed"),
    Mutation("compiled-branch-monitor-off", "hybrid_pin/kernels/compiled_math.py",
             "                if sign[k] != det_sign[k]:",
             "                if False:",
             ("tests/reduction/test_tracker.py",),
             "the compiled quick Newton accepts a state closed in the mirror branch"),
    Mutation("one-path-loads-sign", "hybrid_pin/kernels/compiled_terms.py",
             "            acc -= jac[r, i] * w[r]",
             "            acc += jac[r, i] * w[r]",
             ("tests/reduction/test_loads.py", "tests/kernels/test_compiled.py"),
             "the per-state inverse dynamics adds the loads' generalized force instead of "
             "subtracting it (in the compiled projection that ends it)"),
    Mutation("one-path-payload-ignored", "hybrid_pin/reduction/_engine.py",
             "        model, data = (self.model, self.data) if payload is None else \\\n"
             "            self.payloads.tree(self.model, self.data, payload)\n",
             "        model, data = self.model, self.data\n",
             ("tests/reduction/test_fast.py",),
             "the per-state inverse dynamics runs the unloaded tree when given a payload"),
    Mutation("one-path-lift-skipped", "hybrid_pin/reduction/_engine.py",
             "        if stepper.lifted:", "        if True:",
             ("tests/reduction/test_fast.py", "tests/reduction/test_tracker.py",
              "tests/assembly/test_trajectory.py"),
             "after a robust solve (no compiled lift) the inverse dynamics and a simulator stage "
             "use the previous state's ṡ and s̈"),
    Mutation("one-path-forward-loads-sign", "hybrid_pin/reduction/_engine.py",
             "            rhs += project(buf.R, ext.generalized_force(model, data, s))",
             "            rhs -= project(buf.R, ext.generalized_force(model, data, s))",
             ("tests/reduction/test_loads.py",),
             "the forward dynamics subtracts the loads' generalized force instead of adding it"),
    Mutation("stage-bias-sign", "hybrid_pin/reduction/terms.py",
             "    return m_bar, cg[0]\n", "    return m_bar, -cg[0]\n",
             ("tests/reduction/test_fast.py",),
             "where the one-call forward solve does not decide (a stage with loads, the "
             "checked path) C̄u̇ + Ḡ is added to τ_u instead of subtracted"),
    Mutation("frame-derivative-dadv", "hybrid_pin/closure_derivatives.py",
             "m6[0, a], tw[0, a], tw[1, a] = s_[a], vb[a] - 2.0 * vk[a], vb[a] - vk[a]\n",
             "m6[0, a], tw[0, a], tw[1, a] = s_[a], vb[a] - vk[a], vb[a] - vk[a]\n",
             ("tests/test_closure_derivatives.py",),
             "the closure frames' ∂a/∂ṡ (the rows' G_v, the second-order term of the "
             "derivatives) drops one V_k × S_k"),
    Mutation("closure-force-term-sign", "hybrid_pin/reduction/derivative_algebra.py",
             "                    corr[ci, ck] -= acc\n", "                    corr[ci, ck] += acc\n",
             ("tests/reduction/test_derivatives.py::test_derivatives_match_central_differences",),
             "the closure forces' term of ∂τ/∂s ((S_i × S_k)·F, Pinocchio's term of an external "
             "force held in its joint's frame) enters with the wrong sign"),
    Mutation("loop-columns-short", "hybrid_pin/closure_derivatives.py",
             "            self.loop_rows[k, :3] = (sl.start, sl.stop - sl.start, len(cols))\n",
             "            self.loop_rows[k, :3] = (sl.start, sl.stop - sl.start, len(cols) - 1)\n",
             ("tests/reduction/test_derivatives.py::test_derivatives_match_central_differences",),
             "the rows' B, A, G_v are formed on their loop's columns but one (the last joint "
             "the loop's frames depend on)"),
    Mutation("compiled-stage-bias-sign", "hybrid_pin/kernels/compiled_terms.py",
             "        rhs[a] = tau_u[a] - cg[0, a]", "        rhs[a] = tau_u[a] + cg[0, a]",
             ("tests/reduction/test_fast.py", "tests/kernels/test_compiled.py"),
             "the compiled forward dynamics of a stage or a given state adds C̄u̇ + Ḡ to τ_u"),
)


@dataclass
class Outcome:
    """Result of one run: ``killed``, ``survived``, ``not applicable`` or ``baseline failed``."""

    name: str
    path: str
    tests: str
    outcome: str
    seconds: float
    why: str
    detail: str = ""


def _copy_repo(dest: Path) -> Path:
    target = dest / "repo"
    shutil.copytree(ROOT, target, ignore=IGNORE, symlinks=True)
    return target


def _run_tests(repo: Path, tests: tuple[str, ...], timeout: float) -> tuple[int, str]:
    """Run pytest on ``tests`` inside the copy ``repo``; the copy's package is imported first."""
    env = dict(os.environ, PYTHONPATH=str(repo), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", "-m",
           "not slow", *tests]
    try:
        proc = subprocess.run(cmd, cwd=repo, env=env, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return 124, "timeout"
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    return proc.returncode, lines[-1] if lines else proc.stderr.strip()[-200:]


def _imports_copy(repo: Path) -> bool:
    env = dict(os.environ, PYTHONPATH=str(repo))
    out = subprocess.run([sys.executable, "-c", "import hybrid_pin; print(hybrid_pin.__file__)"],
                         cwd=repo, env=env, capture_output=True, text=True, check=False)
    return out.stdout.strip().startswith(str(repo))


def run(mutations, timeout: float, log=print) -> list[Outcome]:
    """Baselines, then every mutation, each in a fresh temporary copy."""
    results: list[Outcome] = []
    baseline: dict[tuple[str, ...], tuple[int, str]] = {}
    for tests in dict.fromkeys(m.tests for m in mutations):
        with tempfile.TemporaryDirectory(prefix="hp_mut_") as tmp:
            repo = _copy_repo(Path(tmp))
            if not _imports_copy(repo):
                raise RuntimeError("the copy's hybrid_pin is not the one imported; aborting")
            t0 = time.perf_counter()
            baseline[tests] = _run_tests(repo, tests, timeout)
            log(f"baseline {' '.join(tests)}: rc {baseline[tests][0]} "
                f"({time.perf_counter() - t0:.0f} s) {baseline[tests][1]}")
    for m in mutations:
        t0 = time.perf_counter()
        rc0, msg0 = baseline[m.tests]
        with tempfile.TemporaryDirectory(prefix="hp_mut_") as tmp:
            repo = _copy_repo(Path(tmp))
            src = repo / m.path
            text = src.read_text(encoding="utf-8")
            if text.count(m.old) != 1:
                outcome, detail = "not applicable", f"fragment found {text.count(m.old)} times"
            elif rc0 != 0:
                outcome, detail = "baseline failed", msg0
            else:
                src.write_text(text.replace(m.old, m.new), encoding="utf-8")
                rc, detail = _run_tests(repo, m.tests, timeout)
                outcome = "killed" if rc != 0 else "survived"
        res = Outcome(m.name, m.path, " ".join(m.tests), outcome,
                      round(time.perf_counter() - t0, 1), m.why, detail)
        log(f"{m.name}: {outcome} ({res.seconds} s) {detail}")
        results.append(res)
    return results


def table(results: list[Outcome]) -> str:
    """The results as a plain-text table."""
    head = ("mutation", "file", "tests", "outcome", "s")
    rows = [(r.name, r.path, r.tests, r.outcome, f"{r.seconds:.0f}") for r in results]
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    lines = [fmt.format(*head), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*row) for row in rows]
    killed = sum(r.outcome == "killed" for r in results)
    lines.append(f"{killed} of {len(results)} killed")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the mutations; 0 when every mutation is killed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=None, help="mutation names to run")
    parser.add_argument("--json", type=Path, default=ROOT / "out" / "mutation_smoke.json")
    parser.add_argument("--timeout", type=float, default=900.0, help="per test run [s]")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = parser.parse_args(argv)
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name}: {m.path}: {m.why}")
        return 0
    chosen = [m for m in MUTATIONS if args.only is None or m.name in args.only]
    unknown = set(args.only or ()) - {m.name for m in MUTATIONS}
    if unknown:
        parser.error(f"unknown mutations {sorted(unknown)}; known: {[m.name for m in MUTATIONS]}")
    results = run(chosen, args.timeout)
    print(table(results))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps([asdict(r) for r in results], indent=2) + "\n",
                         encoding="utf-8")
    print(f"wrote {args.json}")
    return 0 if all(r.outcome == "killed" for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
