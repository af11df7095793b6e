"""Cross-check a robot's MJCF export against MuJoCo and Pinocchio's MJCF reader.

    python scripts/crosscheck_mujoco.py ROBOT [--states 20] [--seed 0] [--json OUT]
                                        [--assembly-mode LOOP=±1 ...]

ROBOT is a description (``.yaml``) or a generated URDF. The robot is exported with
``hybrid-pin export-mjcf``'s route (:func:`hybrid_pin.cli.export_mjcf.mjcf_for`), compiled in
MuJoCo, and compared at ``--states`` assembled random states (seeded; u uniform inside the
actuated joints' ranges, revolute ones within ±π; a state whose assembly fails with a typed
error, whose J_z has a singular value below ``DEAD_CENTRE_MARGIN`` = 0.05, or where a joint
(a dependent one: the actuated are drawn inside) lies outside its URDF range, is drawn again and
counted as skipped: MuJoCo enforces every joint's range as an end stop, which the minimal form
does not model), joints mapped by name:

* ``residual``: MuJoCo's equality residual (``efc_pos`` of its equality rows) at our s [m, rad];
* ``mass_matrix``: ``mj_fullM`` against ``pin.crba`` on ``robot.model`` (relative, max norm);
* ``bias``: ``qfrc_bias`` against ``pin.rnea(q, v, 0)`` (relative), at ṡ = R u̇, u̇ random;
* ``passive_ddu``: MuJoCo's passive ü (τ = 0) against ``ReducedDynamics.forward_dynamics``
  (relative, 2-norm), with the soft-constraint settings stated in the file. MuJoCo's loops
  are soft: its impedance d is capped at 0.9999 (``mjMAXIMP``), so ü differs by about
  (1 - d) · cond, which passes 1e-3 at most states but not near a dead centre nor on a heavy
  arm whose loops carry large forces (a 3 t·m knuckle crane: 1.5e-3 at sigma_min(J_z) = 0.2):
  reported, it is not part of the verdict;
* ``passive_ddu_rigid_limit``: the same with MuJoCo's ü extrapolated to rigid loops
  (Richardson, second order, from the file's 1 - d and its double and quadruple) — the part
  of the difference that is not MuJoCo's softness;
* ``replay``: our τ_u(t) for 1 s played open-loop into MuJoCo's motors (sampled at the middle
  of each step) from the assembled start; the largest |u_MuJoCo(t) - u(t)| [rad or m]. The
  motion is Fig. 10's for the forging robot (``hybrid_pin.paper.paper_input``) and
  u0 + a sin(π t) (a = 0.2 rad, 0.02 m) from the first state for any other robot;
* ``pinocchio_mjcf``: ``pinocchio.buildModelsAndConstraintsFromMJCF`` reads the file back; its
  constraints' gaps at our s [m, rad].

Prints a table, writes JSON with ``--json``, exits 1 if a check fails (2 on bad input).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.cli.export_mjcf import mjcf_for
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    SolverBudgetError,
)
from hybrid_pin.mjcf import compile_mjcf, site_names
from hybrid_pin.mjcf_maps import joint_addresses
from hybrid_pin.paper import FORGING_U_NAMES, paper_input
from hybrid_pin.robot import parse_assembly_mode_options

#: MuJoCo's equality residual at our s: both sides are exact kinematics of the same tree [m]
TOL_RESIDUAL = 1e-9
#: mj_fullM vs crba, relative: the same inertias, summed in another order
TOL_MASS = 1e-9
#: qfrc_bias vs rnea(q, v, 0), relative: the same recursion, another order
TOL_BIAS = 1e-9
#: passive ü, relative: MuJoCo's constraints are soft (solimp 0.99999, solref 5e-4 s); the
#: soft comparison is reported against this (not a verdict)
TOL_DDU = 1e-3
#: passive ü extrapolated to rigid loops, relative: MuJoCo's softness removed, what is left is
#: the model's difference (8e-9 forging, 5e-7 the six-bar)
TOL_DDU_RIGID = 1e-3
#: the checks reported but not part of the verdict (module docstring)
INFORMATIONAL = ("passive_ddu",)
#: smallest singular value of J_z of a compared state [-]: MuJoCo's soft loops err by about
#: (1 - d) / sigma_min(J_z) with d <= 0.9999, so nearer a dead centre than this the
#: passive-ü comparison measures MuJoCo's softness (3e-3 at sigma 0.024), not the model
DEAD_CENTRE_MARGIN = 0.05
#: open-loop replay for 1 s, largest |Δu| [rad or m]: softness and integration error, grown
#: by the arm's own (gravity) instability
TOL_REPLAY = 1e-3
#: Pinocchio's MJCF reader: its constraints at our s [m]
TOL_PIN_MJCF = 1e-12
REPLAY_T = 1.0  # [s]
MAX_DRAWS = 20  # draws per wanted state before giving up
SKIPPED_ERRORS = (LoopClosureError, AssemblyModeError, SingularConfigurationError,
                  SolverBudgetError)


def is_revolute(robot: Any, joint: str) -> bool:
    """Whether a joint of the robot is revolute (else prismatic)."""
    model = robot.model
    return model.joints[model.getJointId(joint)].shortname().startswith("JointModelR")


def full_mass_matrix(mj_model: Any, data: Any, out: np.ndarray) -> None:
    """MuJoCo's dense M into ``out`` (MuJoCo 4: ``mj_fullM(m, d, dst)``; 3: ``(m, dst, qM)``)."""
    import mujoco

    if hasattr(data, "qM"):
        mujoco.mj_fullM(mj_model, out, data.qM)
    else:
        mujoco.mj_fullM(mj_model, data, out)


def random_states(robot: Any, n: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    """n assembled states (s, u̇) and the number of draws skipped (typed assembly errors)."""
    rng = np.random.default_rng(seed)
    model = robot.model
    lo_all, hi_all = model.lowerPositionLimit, model.upperPositionLimit
    lo = lo_all[robot.u_idx].copy()
    hi = hi_all[robot.u_idx].copy()
    rev = np.array([is_revolute(robot, name) for name in robot.u_names])
    lo[rev] = np.maximum(lo[rev], -np.pi)
    hi[rev] = np.minimum(hi[rev], np.pi)
    rate = np.where(rev, 0.5, 0.05)  # [rad/s], [m/s]
    states: list[np.ndarray] = []
    rates: list[np.ndarray] = []
    skipped = 0
    for _ in range(MAX_DRAWS * n):
        if len(states) == n:
            break
        u = rng.uniform(lo, hi)
        du = rng.uniform(-rate, rate)
        try:
            s = robot.assemble(u)
        except SKIPPED_ERRORS:
            skipped += 1
            continue
        if robot.loops and np.linalg.svd(robot.split_jacobian(s)[1], compute_uv=False)[-1] \
                < DEAD_CENTRE_MARGIN:
            skipped += 1  # too near a dead centre for a soft-loop simulator (module docstring)
            continue
        if np.any(s < lo_all) or np.any(s > hi_all):
            skipped += 1  # a joint against its end stop in MuJoCo (module docstring)
            continue
        states.append(s)
        rates.append(du)
    return states, rates, skipped


def soft_variants(xml_text: str) -> list[str]:
    """The model with the loops' impedance gap 1 - d doubled and quadrupled (for the
    extrapolation of ü to rigid loops); the file's own settings are the first entry."""
    gaps = {float(m.group(1)) for m in re.finditer(r'solimp="([0-9.eE+-]+) ', xml_text)}
    if len(gaps) != 1:
        raise hybrid_pin.HybridPinError(f"expected one solimp setting in the MJCF, got {gaps}")
    d = gaps.pop()
    out = [xml_text]
    for k in (2.0, 4.0):
        dk = repr(1.0 - k * (1.0 - d))
        out.append(re.sub(r'solimp="[0-9.eE+-]+ [0-9.eE+-]+ ', f'solimp="{dk} {dk} ', xml_text))
    return out


def check_states(robot: Any, mj_models: list[Any], states: list[np.ndarray],
                 rates: list[np.ndarray]) -> dict[str, float]:
    """Largest residual, M, bias and passive-ü errors over the states (``mj_models``: the
    file's model, then the two of :func:`soft_variants`)."""
    import mujoco

    model, pdata = robot.model, robot.model.createData()
    dyn = hybrid_pin.ReducedDynamics(robot)
    mj_model = mj_models[0]
    qadr, dofadr = joint_addresses(robot.model, mj_model)
    datas = [mujoco.MjData(m) for m in mj_models]
    worst = {"residual": 0.0, "mass_matrix": 0.0, "bias": 0.0, "passive_ddu": 0.0,
             "passive_ddu_rigid_limit": 0.0}
    ddu_errors = []
    M_mj = np.zeros((mj_model.nv, mj_model.nv))
    u_dofs = dofadr[robot.u_idx]  # u_idx are q indices; nq = nv for 1-dof joints
    for s, du in zip(states, rates):
        ds = robot.velocity(s, du)
        acc = []
        for mj, data in zip(mj_models, datas):
            data.qpos[qadr] = s
            data.qvel[dofadr] = ds
            data.ctrl[:] = 0.0
            mujoco.mj_forward(mj, data)
            acc.append(data.qacc[u_dofs].copy())
        data = datas[0]
        eq_rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        worst["residual"] = max(worst["residual"], float(
            np.abs(data.efc_pos[: data.nefc][eq_rows]).max(initial=0.0)))
        full_mass_matrix(mj_model, data, M_mj)
        M = pin.crba(model, pdata, s)
        M = np.triu(M) + np.triu(M, 1).T
        worst["mass_matrix"] = max(worst["mass_matrix"], float(
            np.abs(M_mj[np.ix_(dofadr, dofadr)] - M).max() / np.abs(M).max()))
        b = pin.rnea(model, pdata, s, ds, np.zeros(model.nv))
        worst["bias"] = max(worst["bias"], float(np.abs(data.qfrc_bias[dofadr] - b).max()
                                                 / max(np.abs(b).max(), 1e-300)))
        ddu = dyn.forward_dynamics(s, ds, np.zeros(robot.n_u))
        scale = max(float(np.linalg.norm(ddu)), 1e-300)
        ddu_errors.append(float(np.linalg.norm(acc[0] - ddu)) / scale)
        # second-order Richardson extrapolation in the impedance gap ε = 1 - d -> 0
        rigid = (8.0 * acc[0] - 6.0 * acc[1] + acc[2]) / 3.0
        worst["passive_ddu_rigid_limit"] = max(worst["passive_ddu_rigid_limit"], float(
            np.linalg.norm(rigid - ddu)) / scale)
    worst["passive_ddu"] = max(ddu_errors)
    worst["passive_ddu_median"] = float(np.median(ddu_errors))
    worst["passive_ddu_over"] = float(sum(e > TOL_DDU for e in ddu_errors))
    return worst


def replay_motion(robot: Any, first_s: np.ndarray, times: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u(t), u̇(t), ü(t) of the replayed motion at ``times`` [s]."""
    if robot.name == "forging" and tuple(robot.u_names) == FORGING_U_NAMES:
        return paper_input(times)
    u0 = first_s[robot.u_idx]
    amp = np.array([0.2 if is_revolute(robot, name) else 0.02 for name in robot.u_names])
    w = np.pi  # [rad/s]
    sin, cos = np.sin(w * times)[:, None], np.cos(w * times)[:, None]
    return u0 + amp * sin, amp * w * cos, -amp * w * w * sin


def replay(robot: Any, mj_model: Any, first_s: np.ndarray) -> float:
    """Largest |u_MuJoCo(t) - u(t)| over REPLAY_T s of open-loop replay of our τ_u(t)."""
    import mujoco

    dt = float(mj_model.opt.timestep)
    steps = int(round(REPLAY_T / dt))
    t_grid = np.arange(steps + 1) * dt
    t_mid = t_grid[:-1] + 0.5 * dt
    dyn = hybrid_pin.ReducedDynamics(robot)
    U, dU, ddU = replay_motion(robot, first_s, np.concatenate([t_grid, t_mid]))
    tau, S = dyn.inverse_dynamics_trajectory(U, dU, ddU)
    n = steps + 1
    u_ref, tau_mid = U[:n], tau[n:]
    qadr, dofadr = joint_addresses(robot.model, mj_model)
    act = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
           for name in robot.u_names]
    data = mujoco.MjData(mj_model)
    data.qpos[qadr] = S[0]
    data.qvel[dofadr] = robot.velocity(S[0], dU[0])
    u_q = qadr[robot.u_idx]
    err = 0.0
    for k in range(steps):
        data.ctrl[act] = tau_mid[k]
        mujoco.mj_step(mj_model, data)
        err = max(err, float(np.abs(data.qpos[u_q] - u_ref[k + 1]).max()))
    return err


def pinocchio_readback(robot: Any, xml_path: Path, states: list[np.ndarray]) -> float | str:
    """Largest constraint gap of Pinocchio's MJCF reading at our states, or why it was skipped."""
    if not hasattr(pin, "buildModelsAndConstraintsFromMJCF"):
        return f"skipped: Pinocchio {pin.__version__} has no buildModelsAndConstraintsFromMJCF"
    out = pin.buildModelsAndConstraintsFromMJCF(str(xml_path))
    model2, constraints = out[0], out[1]
    data2 = model2.createData()
    qmap = np.empty(robot.model.nq, dtype=int)
    for j in range(1, robot.model.njoints):
        j2 = model2.getJointId(robot.model.names[j])
        if j2 >= model2.njoints:
            return f"failed: joint {robot.model.names[j]!r} missing in Pinocchio's reading"
        qmap[robot.model.idx_qs[j]] = model2.idx_qs[j2]
    point = list(constraints.get("point_anchor_constraint_models", []))
    frame = list(constraints.get("frame_anchor_constraint_models", []))
    if len(point) + len(frame) != len(robot.loops):
        return (f"failed: Pinocchio read {len(point)} point and {len(frame)} frame constraints "
                f"for {len(robot.loops)} loops")
    worst = 0.0
    for s in states:
        q2 = np.zeros(model2.nq)
        q2[qmap] = s
        pin.forwardKinematics(model2, data2, q2)
        for c, is_point in [(c, True) for c in point] + [(c, False) for c in frame]:
            m1 = data2.oMi[c.joint1_id] * c.joint1_placement
            m2 = data2.oMi[c.joint2_id] * c.joint2_placement
            if is_point:
                gap = np.linalg.norm(m1.translation - m2.translation)
            else:  # the whole relative placement [m, rad]
                gap = np.linalg.norm(pin.log6(m1.actInv(m2)).vector)
            worst = max(worst, float(gap))
    return worst


def crosscheck(robot: Any, xml_text: str, n_states: int = 20, seed: int = 0,
               xml_path: Path | None = None, do_replay: bool = True) -> dict[str, Any]:
    """All checks of the module docstring; a JSON-ready report with ``passed``."""
    t0 = time.perf_counter()
    variants = [compile_mjcf(text) for text in soft_variants(xml_text)]
    mj_model, warnings = variants[0][0], variants[0][2]
    states, rates, skipped = random_states(robot, n_states, seed)
    if not states:
        raise hybrid_pin.HybridPinError(f"no state of {robot.name} assembled in "
                                        f"{MAX_DRAWS * n_states} draws")
    values: dict[str, Any] = dict(check_states(robot, [v[0] for v in variants], states,
                                               rates))
    tolerances = {"residual": TOL_RESIDUAL, "mass_matrix": TOL_MASS, "bias": TOL_BIAS,
                  "passive_ddu": TOL_DDU, "passive_ddu_rigid_limit": TOL_DDU_RIGID}
    if do_replay:
        values["replay"] = replay(robot, mj_model, states[0])
        tolerances["replay"] = TOL_REPLAY
    if xml_path is not None:
        values["pinocchio_mjcf"] = pinocchio_readback(robot, xml_path, states)
        tolerances["pinocchio_mjcf"] = TOL_PIN_MJCF
    checks = {}
    for name, tol in tolerances.items():
        v = values[name]
        ok = (isinstance(v, str) and v.startswith("skipped")) or (
            not isinstance(v, str) and bool(v <= tol))
        checks[name] = {"value": v, "tolerance": tol, "passed": ok,
                        "verdict": name not in INFORMATIONAL}
    checks["warnings"] = {"value": warnings, "tolerance": [], "passed": not warnings}
    return {"robot": robot.name, "states": len(states), "skipped": skipped, "seed": seed,
            "passive_ddu_median": values["passive_ddu_median"],
            "passive_ddu_states_over_tolerance": int(values["passive_ddu_over"]),
            "sites": [site_names(lp.name) for lp in robot.loops], "checks": checks,
            "passed": all(c["passed"] for c in checks.values() if c.get("verdict", True)),
            "seconds": time.perf_counter() - t0}


def print_table(report: dict[str, Any]) -> None:
    """The report as a table on stdout."""
    print(f"{report['robot']}: {report['states']} states ({report['skipped']} draws skipped), "
          f"seed {report['seed']}")
    print(f"{'check':<24} {'value':>12} {'tolerance':>10}  result")
    for name, c in report["checks"].items():
        v = c["value"]
        text = (f"{v:12.3e}" if isinstance(v, float) else f"{len(v) if isinstance(v, list) else v!s:>12}")
        tol = f"{c['tolerance']:10.1e}" if isinstance(c["tolerance"], float) else f"{'0':>10}"
        result = "ok" if c["passed"] else ("FAIL" if c.get("verdict", True) else "over (soft)")
        print(f"{name:<24} {text} {tol}  {result}")
    print(f"passive ü: median {report['passive_ddu_median']:.2e}, "
          f"{report['passive_ddu_states_over_tolerance']} of {report['states']} states over "
          f"{TOL_DDU:.0e} (MuJoCo's loops are soft; passive_ddu_rigid_limit is its ü "
          "extrapolated to rigid loops)")
    print(f"{'passed' if report['passed'] else 'FAILED'} in {report['seconds']:.1f} s")


def main(argv: list[str] | None = None) -> int:
    """Run the cross-check; 0 if every check passes, 1 otherwise, 2 on bad input."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("robot", help="arm description (.yaml) or generated URDF")
    p.add_argument("--states", type=int, default=20, help="random assembled states (>= 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states")
    p.add_argument("--json", type=Path, help="write the report as JSON here")
    p.add_argument("--no-replay", action="store_true", help="skip the 1 s replay")
    p.add_argument("--assembly-mode", action="append", metavar="LOOP=±1",
                   help="the branch of a loop, as for hybrid-pin export-mjcf (repeatable)")
    args = p.parse_args(argv)
    if args.states < 1:
        p.error("--states must be at least 1")
    import tempfile

    try:
        robot, text = mjcf_for(args.robot, parse_assembly_mode_options(args.assembly_mode))
        with tempfile.TemporaryDirectory(prefix="hybrid_pin_mjcf_") as tmp:
            xml_path = Path(tmp) / "robot.xml"
            xml_path.write_text(text, encoding="utf-8")
            report = crosscheck(robot, text, args.states, args.seed, xml_path,
                                do_replay=not args.no_replay)
    except hybrid_pin.HybridPinError as exc:
        print(f"crosscheck_mujoco: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    print_table(report)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=str) + "\n", encoding="utf-8")
    return 0 if report["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
